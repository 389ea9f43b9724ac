"""The compiled MIP lookup shared by `mip_nearest` and `trilinear`: bilinear in packed levels."""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from aliasing.filters._common import check_inputs
from aliasing.filters.bilinear import bilinear_combine, bilinear_setup
from aliasing.filters.lod import lod
from aliasing.filters.options import FilterOptions

__all__ = ["sample_mip", "level_view", "bilinear_in_level", "linear_levels", "nearest_level", "top_level"]


@njit(cache=True, inline="always")
def level_view(buf, off, widths, heights, nc, k):
    """Level k of a packed pyramid as an (h, w, C) array view."""
    h = heights[k]
    w = widths[k]
    return buf[off[k] : off[k] + h * w * nc].reshape((h, w, nc))


@njit(cache=True, inline="always")
def bilinear_in_level(buf, off, widths, heights, nc, k, u, v, mode, border, out, weight):
    lv = level_view(buf, off, widths, heights, nc, k)
    i0, i1, j0, j1, a, b = bilinear_setup(u, v, widths[k], heights[k], mode)
    for ch in range(nc):
        out[ch] += weight * bilinear_combine(lv, i0, i1, j0, j1, a, b, ch, border)


@njit(cache=True, inline="always")
def nearest_level(lam, q):
    """GL LINEAR_MIPMAP_NEAREST: d = 0 if lambda <= 1/2, else ceil(lambda + 1/2) - 1, clamped to q."""
    if lam <= 0.5:
        return 0
    return min(q, np.int64(math.ceil(lam + 0.5)) - 1)


@njit(cache=True, inline="always")
def linear_levels(lam, q):
    """GL LINEAR_MIPMAP_LINEAR: d1 = floor(lambda), d2 = d1 + 1 (both clamped to q) and the
    weight of d2, frac(lambda); lambda <= 0 is magnification (level 0 alone)."""
    if lam <= 0.0:
        return 0, 0, 0.0
    fl = math.floor(lam)
    d1 = np.int64(fl)
    if d1 >= q:
        return q, q, 0.0
    return d1, d1 + 1, lam - fl


@njit(cache=True, parallel=True)
def _mip_kernel(buf, off, widths, heights, uv, lam, mode, border, nearest, out):
    nc = out.shape[1]
    q = off.shape[0] - 1
    for k in prange(uv.shape[0]):
        for ch in range(nc):
            out[k, ch] = 0.0
        if nearest:
            bilinear_in_level(buf, off, widths, heights, nc, nearest_level(lam[k], q), uv[k, 0], uv[k, 1], mode, border, out[k], 1.0)
        else:
            d1, d2, f = linear_levels(lam[k], q)
            bilinear_in_level(buf, off, widths, heights, nc, d1, uv[k, 0], uv[k, 1], mode, border, out[k], 1.0 - f)
            if f > 0.0:
                bilinear_in_level(buf, off, widths, heights, nc, d2, uv[k, 0], uv[k, 1], mode, border, out[k], f)


def top_level(lam_max: float, q: int) -> int:
    """The coarsest level a blend between floor(lambda) and floor(lambda) + 1 reads: none beyond
    the base when nothing minifies (lambda <= 0)."""
    if not lam_max > 0.0:
        return 0
    return min(q, int(math.floor(lam_max)) + 1)


def sample_mip(texture, uv, jacobian, options, *, nearest: bool, diagnostics=None):
    """Shared body of `mip_nearest.sample` and `trilinear.sample`; returns (colours, lambda).

    ``diagnostics``, if a dict, receives ``lod`` (lambda, clamped) and ``texels`` (texels read).

    Only the levels the frame touches (up to the coarsest lambda asks for) are built.
    """
    options = options or FilterOptions()
    uv, jac = check_inputs(texture, uv, jacobian)
    pyr = texture.mip(options.linear_light)
    q = pyr.n_levels - 1
    lam = np.minimum(lod(jac, options), float(q))  # clamp to the coarsest level: finite
    top = 0 if not len(lam) else (int(nearest_level(lam.max(), q)) if nearest else top_level(lam.max(), q))
    buf, off, widths, heights = pyr.packed(top)
    out = np.empty((len(uv), texture.channels))
    _mip_kernel(buf, off, widths, heights, uv, lam, texture.wrap_code, texture.border_linear, nearest, out)
    if diagnostics is not None:
        two = (lam > 0) & (lam < q) & (lam != np.floor(lam)) & (not nearest)
        diagnostics.update(lod=lam, texels=np.where(two, 8, 4))
    return out, lam
