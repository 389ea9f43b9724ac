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
tiled file is cached (`texture_file`) under the texture's content digest and the maketx settings,
in a per-user folder, and verified before use. Coverage is ours by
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
from aliasing.peers.base import MethodInfo, PeerFamily, PeerImage, black_border, check_wrap, composite

__all__ = ["FAMILY", "texture_file", "cache_folder", "MAKETX_SETTINGS", "wraps"]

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


def wraps(texture) -> dict:
    """The wrap modes OIIO reproduces for ``texture``: periodic, clamp, mirror, and border only
    where the border colour is black (its one border colour)."""
    return {"repeat": "Periodic", "clamp": "Clamp", "mirror": "Mirror"} | ({"border": "Black"} if black_border(texture) else {})


def describe(mode: str) -> MethodInfo:
    mip, _, interp = mode.partition("-")
    mips = mip != "nomip"
    return MethodInfo(f"oiio:{mode}", summary=f"OpenImageIO TextureSystem: MIP mode {MIPS[mip]}, interpolation {INTERPS[interp or 'bilinear']} "
                                             f"(closest to our {_CLOSEST[mip]})",
                      citation="OpenImageIO TextureSystem (texturesys.cpp); maketx, box filter", module=__name__,
                      reads=frozenset({"footprint"}), storage="4/3" if mips else "1", storage_ratio=4 / 3 if mips else 1.0, cost=8.0,
                      compile_group="oiio", family="oiio", closest=_CLOSEST[mip] if interp in ("", "bilinear") else "")


#: What maketx is asked for: part of every cached file's key (another setting is another file).
MAKETX_SETTINGS = (("maketx:filtername", "box"),)
_VERIFIED: dict = {}  # path -> (size, mtime_ns) of the cached files verified by this process


def cache_folder() -> Path:
    """The per-user folder of the MIP files: ``$XDG_CACHE_HOME/aliasing/oiio`` (default
    ``~/.cache``), else ``TMPDIR/aliasing-oiio-UID`` where the home cannot be written; created
    private (0700) and refused, by name, if another user owns it or others may write in it (a
    shared temporary folder let anyone plant a file under a texture's name)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    for folder in (Path(base) / "aliasing" / "oiio", Path(tempfile.gettempdir()) / f"aliasing-oiio-{os.getuid()}"):
        try:
            folder.mkdir(parents=True, exist_ok=True, mode=0o700)
        except OSError:
            continue
        st = folder.stat()
        if st.st_uid != os.getuid() or st.st_mode & 0o022:
            raise FilterError(f"oiio: the MIP cache folder {str(folder)!r} is owned by another user or writable by others; "
                              f"remove it (or set XDG_CACHE_HOME to a folder of your own)")
        return folder
    raise FilterError("oiio: no folder for the MIP cache can be created (neither under XDG_CACHE_HOME or ~/.cache nor the temporary "
                      "folder); set XDG_CACHE_HOME to a writable folder")


def _key(lin: np.ndarray) -> str:
    import OpenImageIO as oiio

    h = hashlib.sha256()
    h.update(repr((lin.shape, str(lin.dtype), MAKETX_SETTINGS, oiio.__version__)).encode())
    h.update(lin.tobytes())
    return h.hexdigest()[:32]


def _file_digest(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _why_not(path: Path, lin: np.ndarray) -> str:
    """"" if ``path`` is the MIP file of ``lin`` this cache wrote (its digest as recorded beside it,
    its level 0 the texels, every level there), else what is wrong with it."""
    import OpenImageIO as oiio

    side = path.with_suffix(".sha256")
    try:
        if side.read_text().strip() != _file_digest(path):
            return "its content differs from the digest recorded when it was written (truncated or changed)"
    except OSError as e:
        return f"it or its digest cannot be read ({e.strerror})"
    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        return f"OpenImageIO cannot open it ({' '.join(oiio.geterror().split())})"
    try:
        spec = inp.spec()
        if (spec.height, spec.width, spec.nchannels) != lin.shape:
            return f"it holds a {spec.width} x {spec.height} x {spec.nchannels} image, not this {lin.shape[1]} x {lin.shape[0]} texture"
        px = inp.read_image(0, 0, 0, spec.nchannels, "float")
        if px is None or not np.array_equal(np.asarray(px, np.float32).reshape(lin.shape), lin):
            return "its level 0 is not this texture's texels"
        levels = 1
        while inp.seek_subimage(0, levels):
            levels += 1
        want = int(max(lin.shape[0], lin.shape[1])).bit_length()  # maketx halves down to 1 x 1
        if levels != want:
            return f"it holds {levels} MIP levels, not {want}"
    finally:
        inp.close()
    return ""


def texture_file(texture) -> str:
    """A tiled, MIP-mapped (box filter) float32 file of ``texture``'s linear texels, made by maketx
    once per content and settings and kept in `cache_folder` as KEY.tx (KEY: the SHA-256 of the
    texels, their shape and `MAKETX_SETTINGS`) with KEY.sha256 (the file's own digest). A file is
    verified before its first use in a process (`_why_not`); a corrupt or foreign one is rebuilt,
    with a warning naming it (a corrupt file had broken every later run without saying it was a
    cache)."""
    import OpenImageIO as oiio

    lin = np.ascontiguousarray(texture.linear, dtype=np.float32)
    key = _key(lin)
    folder = cache_folder()
    path = folder / f"{key}.tx"
    if path.is_file():
        st = path.stat()
        if _VERIFIED.get(str(path)) == (st.st_size, st.st_mtime_ns):
            return str(path)
        why = _why_not(path, lin)
        if not why:
            _VERIFIED[str(path)] = (st.st_size, st.st_mtime_ns)
            return str(path)
        import warnings

        warnings.warn(f"oiio: the cached MIP file {str(path)!r} was not usable ({why}): rebuilt", RuntimeWarning, stacklevel=2)
        oiio.TextureSystem().invalidate(str(path), True)  # (the shared texture cache may hold the old file open)
    cfg = oiio.ImageSpec()
    for name, value in MAKETX_SETTINGS:
        cfg.attribute(name, value)
    tmp = folder / f".{key}.{os.getpid()}.tx"
    if not oiio.ImageBufAlgo.make_texture(oiio.MakeTxTexture, oiio.ImageBuf(lin), str(tmp), cfg):
        raise FilterError(f"OpenImageIO's maketx could not build the texture's MIP levels: {' '.join(oiio.geterror().split())}")
    digest = _file_digest(tmp)
    side_tmp = folder / f".{key}.{os.getpid()}.sha256"
    side_tmp.write_text(digest + "\n")
    os.replace(side_tmp, path.with_suffix(".sha256"))  # atomic, the digest first: another process may be writing the same files
    os.replace(tmp, path)
    st = path.stat()
    _VERIFIED[str(path)] = (st.st_size, st.st_mtime_ns)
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
        wrap = check_wrap(tex, wraps(tex), f"oiio:{mode}", obj.texture)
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
                    tuple(MIPS), _VALID, parse, draw, describe, options=("max_aniso",), wraps=wraps)
