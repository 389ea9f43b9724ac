"""RIP-map filtering: each axis of the texture coarsened on its own (docs/texture-mapping.md, "MIP and RIP maps").

Notes
-----
The footprint's extent along each texture axis, in texels per pixel, is the side of the axis-aligned
bounding box of the pixel's parallelogram J [-1/2, 1/2]^2: rho_u = |du/dx| + |du/dy|,
rho_v = |dv/dx| + |dv/dy| (for an axis-aligned footprint, J diagonal, these are GL's per-axis
scales); lambda_u = clamp(log2 rho_u + bias, min_lod, max_lod) and likewise lambda_v, each then
clamped to its axis' coarsest level.
Level (i, j) of the RIP map is reduced 2^i along u and 2^j along v. With i0 = floor(lambda_u),
i1 = i0 + 1, f_u = frac(lambda_u) (magnification, lambda <= 0, uses i0 = i1 = 0) and likewise j,
the result blends the four neighbouring levels bilinearly sampled:

    (1 - f_u)(1 - f_v) T(i0, j0) + f_u (1 - f_v) T(i1, j0) + (1 - f_u) f_v T(i0, j1) + f_u f_v T(i1, j1).

A RIP map removes the over-blur of an isotropic MIP level only for axis-aligned anisotropy: when
the footprint is rotated with respect to the texture axes (an in-plane rotation), the bounding box
grows along both axes and RIP blurs like (or more than) trilinear. Storage is 4x the base level (docs/texture-mapping.md).

References
----------
.. [1] P. Heckbert, "Survey of Texture Mapping", IEEE CG&A 6(11), 1986 (the pyramid prefilters this one
   generalises: reduced along each axis on its own).
.. [2] OpenGL 4.6 core specification, section 8.14.3 (the level and blend rules reused per axis).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from aliasing.filters._common import flat_views, sample_on_row, shade_fused, write_pixel, pixel_jacobian
from aliasing.footprint import UNIT_SQUARE, FootprintShape, box_extents
from aliasing.filters.descriptor import FilterDescriptor
from aliasing.jit import CHUNK, KERNEL, n_chunks
from aliasing.filters._mip import level_channel, level_setup, levels_read, linear_levels, top_level
from aliasing.filters.lod import lambda_of
from aliasing.filters.options import FilterOptions
from aliasing.raster.fragments import JacobianTerms

__all__ = ["sample", "shade_pixels", "rip_lods", "DESCRIPTOR"]


@njit(parallel=True, **KERNEL)
def _rip_lods(jac, uv_image, idx, jw, jh, bias, min_lod, max_lod, qu, qv, out):
    """(lambda_u, lambda_v) for flat pixel indices straight from the Jacobian's terms and the
    (H, W, 2) uv buffer, scaled by (jw, jh) to texels per pixel on the fly."""
    uv = uv_image.reshape(-1, 2)
    for k in prange(idx.shape[0]):
        p = np.uint64(idx[k])
        j00, j01, j10, j11 = pixel_jacobian(jac, uv, p, jw, jh)
        ru, rv = box_extents(j00, j01, j10, j11)
        out[k, 0] = min(lambda_of(ru, bias, min_lod, max_lod), qu)
        out[k, 1] = min(lambda_of(rv, bias, min_lod, max_lod), qv)


def rip_lods(texture, jacobian, options) -> np.ndarray:
    """(lambda_u, lambda_v) per pixel (N, 2), clamped to each axis' coarsest level."""
    pyr = texture.rip(options.linear_light)
    jacobian = np.ascontiguousarray(jacobian, dtype=np.float64)
    n = len(jacobian)
    out = np.empty((n, 2))
    # the (N, 2, 2) Jacobian as terms of one constant triangle per lookup (no uv is read)
    _rip_lods(JacobianTerms.explicit(jacobian).args(), np.zeros((1, n, 2)), np.arange(n, dtype=np.int64), 1.0, 1.0,
              options.lod_bias, options.min_lod, options.max_lod, float(pyr.n_levels_u - 1), float(pyr.n_levels_v - 1), out)
    return out


@njit(**KERNEL)
def _rip_rows(k0, k1, buf, off, widths, heights, nc, nj, qu, qv, uv_image, idx, lam, mode, border, image):
    uv, out, px = flat_views(uv_image, image)
    # unsigned indices; each of the (up to) four levels set up once for all channels and its
    # values added in place (`aliasing.filters._mip.level_channel`)
    for k in range(np.uint64(k0), np.uint64(k1)):
        p = np.uint64(idx[k])
        u = uv[p, 0]
        v = uv[p, 1]
        for ch in range(nc):
            px[ch] = 0.0
        i0, i1, fu = linear_levels(lam[k, 0], qu)
        j0, j1, fv = linear_levels(lam[k, 1], qv)
        for a in range(2):
            wi = (1.0 - fu) if a == 0 else fu
            if wi == 0.0:
                continue
            i = i0 if a == 0 else i1
            for b in range(2):
                wj = (1.0 - fv) if b == 0 else fv
                if wj == 0.0:
                    continue
                j = j0 if b == 0 else j1
                base, w, ti0, ti1, tj0, tj1, w00, w10, w01, w11 = level_setup(off, widths, heights, i * nj + j, u, v, mode, wi * wj)
                for ch in range(nc):
                    px[ch] += level_channel(buf, base, w, nc, ti0, ti1, tj0, tj1, w00, w10, w01, w11, ch, border)
        write_pixel(out, p, px, nc)


@njit(parallel=True, **KERNEL)
def _rip_kernel(buf, off, widths, heights, nc, nj, qu, qv, uv_image, idx, lam, mode, border, image):
    n = idx.shape[0]
    for c in prange(n_chunks(n)):
        _rip_rows(c * CHUNK, min(n, (c + 1) * CHUNK), buf, off, widths, heights, nc, nj, qu, qv, uv_image, idx, lam, mode, border, image)


def _shade(texture, uv_image, jac, idx, jw, jh, image, options, diagnostics):
    """The one body of `sample` and `shade_pixels`: levels from the Jacobian's terms, then lookups
    written into ``image`` at the flat pixel indices ``idx``."""
    pyr = texture.rip(options.linear_light)
    qu, qv = pyr.n_levels_u - 1, pyr.n_levels_v - 1
    lam = np.empty((len(idx), 2))
    _rip_lods(jac, uv_image, idx, jw, jh, options.lod_bias, options.min_lod, options.max_lod, float(qu), float(qv), lam)
    top_i = 0 if not len(lam) else top_level(lam[:, 0].max(), qu)
    top_j = 0 if not len(lam) else top_level(lam[:, 1].max(), qv)
    buf, off, widths, heights = pyr.packed(top_i, top_j)
    _rip_kernel(buf, off, widths, heights, texture.channels, top_j + 1, min(qu, top_i), min(qv, top_j), uv_image, idx, lam,
                texture.wrap_code, texture.border_linear, image)
    if diagnostics is not None:
        diagnostics.update(lod_u=lam[:, 0], lod_v=lam[:, 1], texels=4 * levels_read(lam[:, 0], qu) * levels_read(lam[:, 1], qv))


def sample(texture, uv, jacobian, *, options=None, diagnostics=None) -> np.ndarray:
    """RIP-map lookups at uv (N, 2) with Jacobians (N, 2, 2) in texels per pixel; (N, C) float64.

    ``diagnostics``, if a dict, receives ``lod_u``, ``lod_v`` and ``texels`` (texels read) per pixel.
    """
    options = options or FilterOptions()
    return sample_on_row(_shade, texture, uv, jacobian, options, diagnostics)[0]


def shade_pixels(texture, fragments, idx, image, options, diagnostics=None) -> bool:
    """The renderer's fused pass (`aliasing.filters._common.shade_fused`); False where it does not apply."""
    return shade_fused(_shade, texture, fragments, idx, image, options, diagnostics)


def view(texture, uv, jacobian, options) -> FootprintShape:
    """The rectangle 2^lambda_u x 2^lambda_v texels that RIP level (lambda_u, lambda_v) stands for."""
    d = {}
    sample(texture, uv, jacobian, options=options, diagnostics=d)
    lu, lv = float(d["lod_u"][0]), float(d["lod_v"][0])
    centre = np.asarray(uv, float)[0] * [texture.width, texture.height]
    return FootprintShape("RIP: rectangle of levels", f"levels ({lu:.2f}, {lv:.2f})",
                          curves=((centre + UNIT_SQUARE * [2.0 ** lu, 2.0 ** lv], "region"),),
                          grid=(int(math.floor(lu)), int(math.floor(lv))), pyramid="rip", values={"lod_uv": (lu, lv)})


DESCRIPTOR = FilterDescriptor(
    "rip", sample, reads=frozenset({"footprint", "rip"}), storage="4", cost=4.0, diagnostics=("lod_u", "lod_v", "texels"),
    shade=shade_pixels, compile_cost=5.0, citation="Heckbert 1986 (pyramid prefilters), reduced per axis; OpenGL 4.6 core, section 8.14.3 per axis",
    summary="RIP map: per-axis levels from the footprint's bounding box, four levels blended",
    maps=(("lod_u", "RIP λ_u", "viridis"), ("lod_v", "RIP λ_v", "viridis")), view=view,
    honours=("lod_bias", "min_lod", "max_lod", "derivatives", "linear_light"))
