"""``oiio:`` methods: OpenImageIO's `TextureSystem` (the texture engine of film renderers such as
Arnold and OSL-based ones) looking up each covered pixel with this project's exact uv and Jacobian.

Modes (``oiio:MIP`` or ``oiio:MIP-INTERP``):

- MIP: ``nomip`` (the full-resolution image only), ``onelevel`` (one MIP level per lookup),
  ``trilinear`` (two levels blended), ``aniso`` (OIIO's anisotropic filter: several probes along
  the major axis, up to the option ``max_aniso`` of them, OIIO's ``anisotropic``; the one
  `FilterOptions` field honoured);
- INTERP: ``bilinear`` (the default, so that ``oiio:trilinear`` is the same rule as our
  trilinear), ``closest``, ``bicubic``, ``smartbicubic`` (OIIO's own default: bicubic only
  where magnified).

Conventions: OIIO's (s, t) are our (u, v): t = 0 is the first scanline (the top row), texel
centres at ((i + 1/2)/W, (j + 1/2)/H); its derivatives are in [0, 1] texture units per pixel,
dsdx = du/dx, dtdx = dv/dx, dsdy = du/dy, dtdy = dv/dy with y our row direction (the sign of a
derivative does not change a footprint). The MIP pyramid is built by ``maketx`` with a box
filter from the linear-light texels (float32), so levels average linear light like ours; the
tiled file is cached per texture content in the temporary folder. Coverage is ours by
construction (OIIO has no rasterizer): only the lookups are OIIO's. The times include one Python
call per pixel (the Python binding has no batched lookup), so they overstate OIIO's cost.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from aliasing.errors import FilterError, suggest
from aliasing.peers.base import MethodInfo, PeerFamily, PeerImage, check_wrap, composite

__all__ = ["FAMILY", "texture_file"]

MIPS = {"nomip": "NoMIP", "onelevel": "OneLevel", "trilinear": "Trilinear", "aniso": "Aniso"}
INTERPS = {"bilinear": "Bilinear", "closest": "Closest", "bicubic": "Bicubic", "smartbicubic": "SmartBicubic"}
_VALID = f"oiio:MIP or oiio:MIP-INTERP with MIP one of {', '.join(MIPS)} and INTERP one of {', '.join(INTERPS)} (default bilinear)"
_CLOSEST = {"nomip": "bilinear", "onelevel": "mip_nearest", "trilinear": "trilinear", "aniso": "aniso"}


def parse(mode: str) -> str:
    mip, _, interp = mode.partition("-")
    if mip not in MIPS:
        raise FilterError(f"unknown OpenImageIO MIP mode {mip!r} in oiio:{mode}{suggest(mip, MIPS)}; valid: {_VALID}")
    if interp and interp not in INTERPS:
        raise FilterError(f"unknown OpenImageIO interpolation {interp!r} in oiio:{mode}{suggest(interp, INTERPS)}; valid: {_VALID}")
    return mip if interp in ("", "bilinear") else f"{mip}-{interp}"  # one spelling per state


def describe(mode: str) -> MethodInfo:
    mip, _, interp = mode.partition("-")
    mips = mip != "nomip"
    return MethodInfo(f"oiio:{mode}", summary=f"OpenImageIO TextureSystem: MIP mode {MIPS[mip]}, interpolation {INTERPS[interp or 'bilinear']} "
                                             f"(closest to our {_CLOSEST[mip]})",
                      citation="OpenImageIO TextureSystem (texturesys.cpp); maketx, box filter", module=__name__,
                      reads=frozenset({"footprint"}), storage="4/3" if mips else "1", storage_ratio=4 / 3 if mips else 1.0, cost=8.0,
                      compile_group="oiio", family="oiio", closest=_CLOSEST[mip] if interp in ("", "bilinear") else "")


def texture_file(texture) -> str:
    """A tiled, MIP-mapped (box filter) float32 file of ``texture``'s linear texels, made once per
    content by maketx and kept in the temporary folder."""
    import OpenImageIO as oiio

    lin = np.ascontiguousarray(texture.linear, dtype=np.float32)
    key = hashlib.sha256(lin.tobytes() + str(lin.shape).encode()).hexdigest()[:24]
    folder = Path(tempfile.gettempdir()) / "aliasing-oiio"
    folder.mkdir(exist_ok=True)
    path = folder / f"{key}.tx"
    if not path.is_file():
        cfg = oiio.ImageSpec()
        cfg.attribute("maketx:filtername", "box")
        tmp = folder / f".{key}.{os.getpid()}.tx"
        if not oiio.ImageBufAlgo.make_texture(oiio.MakeTxTexture, oiio.ImageBuf(lin), str(tmp), cfg):
            raise FilterError(f"OpenImageIO's maketx could not build the texture's MIP levels: {oiio.geterror()}")
        os.replace(tmp, path)  # atomic: another process may be writing the same file
    return str(path)


@np.errstate(all="ignore")
def draw(scene, mode: str, fragments, options) -> PeerImage:
    import OpenImageIO as oiio

    from aliasing.components import require

    require("oiio")
    if fragments.jacobian_terms is None:
        raise FilterError("oiio: methods need the fragments' Jacobian (rasterize with jacobian=True; render() plans it)")
    mip, _, interp = mode.partition("-")
    t0 = time.perf_counter()
    ts = oiio.TextureSystem()
    opt = oiio.TextureOpt()
    opt.mipmode = getattr(oiio.MipMode, MIPS[mip])
    opt.interpmode = getattr(oiio.InterpMode, INTERPS[interp or "bilinear"])
    opt.anisotropic = int(options.max_aniso)
    mask = fragments.mask
    rgb = np.zeros(mask.shape + (3,))
    jobs = []
    for k, obj in enumerate(scene.objects):
        tex = scene.textures[obj.texture]
        wrap = check_wrap(tex, {"repeat": "Periodic", "clamp": "Clamp", "mirror": "Mirror"} | (
            {"border": "Black"} if not np.any(tex.border_linear[:3]) else {}), f"oiio:{mode}")
        sel = mask & (fragments.object_id == k) if len(scene.objects) > 1 else mask
        jobs.append((texture_file(tex), wrap, tex.channels, np.flatnonzero(sel)))
    duv = fragments.duv.reshape(-1, 2, 2)  # (made from the Jacobian's terms: ours, not the peer's time)
    t1 = time.perf_counter()
    uv = fragments.uv.reshape(-1, 2)
    flat = rgb.reshape(-1, 3)
    for path, wrap, nc, idx in jobs:
        opt.swrap = opt.twrap = getattr(oiio.Wrap, wrap)
        texture = ts.texture
        u, v = uv[idx, 0].tolist(), uv[idx, 1].tolist()
        j = duv[idx]
        dudx, dvdx, dudy, dvdy = j[:, 0, 0].tolist(), j[:, 1, 0].tolist(), j[:, 0, 1].tolist(), j[:, 1, 1].tolist()
        out = [texture(path, opt, u[i], v[i], dudx[i], dvdx[i], dudy[i], dvdy[i], nc) for i in range(len(idx))]
        vals = np.asarray(out, dtype=np.float64).reshape(len(idx), nc)
        flat[idx] = vals[:, :3] if nc >= 3 else np.repeat(vals[:, :1], 3, axis=1)
    t2 = time.perf_counter()
    if ts.has_error():
        raise FilterError(f"OpenImageIO's TextureSystem failed: {ts.geterror()}")
    return PeerImage(composite(rgb, mask, scene.render.background), mask.copy(), {"setup": t1 - t0, "shade": t2 - t1})


FAMILY = PeerFamily("oiio", "OpenImageIO's TextureSystem with this project's exact per-pixel uv and Jacobian", "oiio",
                    tuple(MIPS), _VALID, parse, draw, describe, options=("max_aniso",))
