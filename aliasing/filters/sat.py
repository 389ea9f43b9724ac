"""Summed-area-table filtering (Crow 1984): the exact box average over the footprint's bounding box.

Notes
-----
The pixel footprint, the parallelogram uv + J [-1/2, 1/2]^2 (texels), is replaced by its
axis-aligned bounding rectangle of half-extents e_u = (|du/dx| + |du/dy|) / 2 and
e_v = (|dv/dx| + |dv/dy|) / 2, at least half a texel each (below that the table degenerates to a
box-reconstructed point sample). The result is the exact mean of the box-reconstructed texture
over that rectangle:

    (1 / area) [F(x1, y1) - F(x0, y1) - F(x1, y0) + F(x0, y0)],   F(x, y) = integral over [0,x] x [0,y],

with F from the summed-area table by bilinear interpolation (the table holds T - T[0, 0], which is
added back: a constant texture then stays exactly constant). Wrap modes: repeat (and mirror, with
the table of the mirrored 2W x 2H period) use F(x, y) = a b S + a R(y') + b C(x') + F(x', y') for
x = a W + x', y = b H + y'; clamp and border split each axis into the parts below, inside and above
the texture (edge texels or the border colour outside). A rectangle inside one period (inside the
texture, for clamp and border), the common case, is the four values of F alone, their interpolation
set up once for all channels: every other term is an exact zero there, so the same bits. Storage:
one level, in float64 (counted).

References
----------
.. [1] F. C. Crow, "Summed-Area Tables for Texture Mapping", SIGGRAPH 1984.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from aliasing.filters._common import flat_views, sample_on_row, shade_fused, write_pixel, pixel_jacobian
from aliasing.footprint import box_extents
from aliasing.filters.descriptor import FilterDescriptor
from aliasing.jit import CHUNK, KERNEL, n_chunks
from aliasing.texture.sat import SummedAreaTable
from aliasing.texture.wrap import BORDER, CLAMP

__all__ = ["sample", "shade_pixels", "table_for", "DESCRIPTOR"]


@njit(cache=True, inline="always")
def _f_axis(x, n):
    """The interpolation setup of F along one axis of n texels: (cell, weight of the next entry)."""
    x = min(max(x, 0.0), float(n))
    i = min(np.int64(math.floor(x)), n - 1)
    return i, x - i


@njit(cache=True, inline="always")
def _f_at(t, i, a, j, b, ch):
    """F by bilinear interpolation of the table from its two axis setups (`_f_axis`)."""
    i = np.uint64(i)  # unsigned (`aliasing.jit`)
    j = np.uint64(j)
    c = np.uint64(ch)
    one = np.uint64(1)
    return ((1 - a) * (1 - b) * t[j, i, c] + a * (1 - b) * t[j, i + one, c]
            + (1 - a) * b * t[j + one, i, c] + a * b * t[j + one, i + one, c])


@njit(cache=True, inline="always")
def _f_in(t, x, y, ch):
    """F(x, y) for 0 <= x <= W, 0 <= y <= H."""
    i, a = _f_axis(x, t.shape[1] - 1)
    j, b = _f_axis(y, t.shape[0] - 1)
    return _f_at(t, i, a, j, b, ch)


@njit(cache=True, inline="always")
def _within(x0, x1, n, periodic):
    """The rectangle's side [x0, x1] moved into [0, n] by whole periods (periodic), or as it is
    (clamp, border), and whether it lies there: then every other term of `_box_periodic` /
    `_box_clamped` is an exact zero and the box is four values of `_f_in` (the same bits)."""
    if periodic:
        lo = x0 - math.floor(x0 / n) * n
        d = x1 - x0
        if math.floor(d / n) != 0.0:
            return False, lo, lo
        hi = lo + d  # (the remainder d - 0 * n is d)
        return math.floor(lo / n) == 0.0 and math.floor(hi / n) == 0.0, lo, hi
    return x0 >= 0.0 and x1 <= n, x0, x1


@njit(cache=True, inline="always")
def _f_periodic(t, x, y, ch):
    h = t.shape[0] - 1
    w = t.shape[1] - 1
    a = math.floor(x / w)
    b = math.floor(y / h)
    xr = x - a * w
    yr = y - b * h
    return a * b * t[h, w, ch] + a * _f_in(t, w, yr, ch) + b * _f_in(t, xr, h, ch) + _f_in(t, xr, yr, ch)


@njit(cache=True, inline="always")
def _box_periodic(t, x0, x1, y0, y1, ch):
    """Integral of the periodic texture over [x0, x1] x [y0, y1], split into whole periods (each
    the table's total) and remainders evaluated near the origin: F at 1e11 texels lost every
    digit to cancellation (found by hypothesis)."""
    h = t.shape[0] - 1
    w = t.shape[1] - 1
    xa = x0 - math.floor(x0 / w) * w
    ya = y0 - math.floor(y0 / h) * h
    dx = x1 - x0
    dy = y1 - y0
    nx = math.floor(dx / w)
    ny = math.floor(dy / h)
    rx = dx - nx * w
    ry = dy - ny * h
    if nx > 2**20 or ny > 2**20:
        # over a million periods: the mean, within (w / dx + h / dy) max|T| <= 2^-19 max|T| of
        # the exact box (the leftover strips are at most one period wide)
        return dx * dy * t[h, w, ch] / (w * h)

    def box(xl, xh, yl, yh):
        return _f_periodic(t, xh, yh, ch) - _f_periodic(t, xl, yh, ch) - _f_periodic(t, xh, yl, ch) + _f_periodic(t, xl, yl, ch)

    return (nx * ny * t[h, w, ch] + nx * box(xa, xa + w, ya, ya + ry) + ny * box(xa, xa + rx, ya, ya + h)
            + box(xa, xa + rx, ya, ya + ry))


@njit(cache=True, inline="always")
def _segments(lo, hi, n):
    """Split [lo, hi] into (below 0, inside [0, n], above n) lengths and the inside bounds."""
    below = max(0.0, min(hi, 0.0) - lo)
    above = max(0.0, hi - max(lo, float(n)))
    ilo = min(max(lo, 0.0), float(n))
    ihi = min(max(hi, 0.0), float(n))
    return below, above, ilo, ihi


@njit(cache=True, inline="always")
def _box_clamped(t, x0, x1, y0, y1, ch, border_mode, border):
    """Integral over [x0, x1] x [y0, y1] of the edge-extended (clamp) or bordered texture."""
    h = t.shape[0] - 1
    w = t.shape[1] - 1
    bx0, bx1, ix0, ix1 = _segments(x0, x1, w)
    by0, by1, iy0, iy1 = _segments(y0, y1, h)
    inner = _f_in(t, ix1, iy1, ch) - _f_in(t, ix0, iy1, ch) - _f_in(t, ix1, iy0, ch) + _f_in(t, ix0, iy0, ch)
    area_in = (ix1 - ix0) * (iy1 - iy0)
    area = (x1 - x0) * (y1 - y0)
    if border_mode:
        return inner + (area - area_in) * border[ch]
    # edge strips: the first/last column (row) integrated over the inside span, times the outside length
    col0 = _f_in(t, 1.0, iy1, ch) - _f_in(t, 1.0, iy0, ch)
    col1 = (_f_in(t, w, iy1, ch) - _f_in(t, w, iy0, ch)) - (_f_in(t, w - 1.0, iy1, ch) - _f_in(t, w - 1.0, iy0, ch))
    row0 = _f_in(t, ix1, 1.0, ch) - _f_in(t, ix0, 1.0, ch)
    row1 = (_f_in(t, ix1, h, ch) - _f_in(t, ix0, h, ch)) - (_f_in(t, ix1, h - 1.0, ch) - _f_in(t, ix0, h - 1.0, ch))
    c00 = t[1, 1, ch] - t[1, 0, ch] - t[0, 1, ch] + t[0, 0, ch]
    c10 = t[1, w, ch] - t[1, w - 1, ch] - t[0, w, ch] + t[0, w - 1, ch]
    c01 = t[h, 1, ch] - t[h, 0, ch] - t[h - 1, 1, ch] + t[h - 1, 0, ch]
    c11 = t[h, w, ch] - t[h, w - 1, ch] - t[h - 1, w, ch] + t[h - 1, w - 1, ch]
    return (inner + bx0 * col0 + bx1 * col1 + by0 * row0 + by1 * row1
            + bx0 * by0 * c00 + bx1 * by0 * c10 + bx0 * by1 * c01 + bx1 * by1 * c11)


@njit(**KERNEL)
def _sat_rows(k0, k1, t, offset, nc, uv_image, jac, idx, jw, jh, w0, h0, mode, border, image, texels):
    """Pixels idx[k0:k1] of ``image`` (H, W, C'), uv read in place from the (H, W, 2) buffer and
    the uv Jacobian made from its terms, scaled by (jw, jh) to texels per pixel."""
    periodic = mode != CLAMP and mode != BORDER
    uv, out, px = flat_views(uv_image, image)
    h0t = t.shape[0] - 1
    w0t = t.shape[1] - 1
    for k in range(np.uint64(k0), np.uint64(k1)):
        p = np.uint64(idx[k])  # unsigned (`aliasing.jit`)
        j00, j01, j10, j11 = pixel_jacobian(jac, uv, p, jw, jh)
        # the rectangle in the table's texel units (the base level's, scaled to the period)
        cx = uv[p, 0] * w0
        cy = uv[p, 1] * h0
        bu, bv = box_extents(j00, j01, j10, j11)
        eu = max(0.5 * bu, 0.5)
        ev = max(0.5 * bv, 0.5)
        x0, x1, y0, y1 = cx - eu, cx + eu, cy - ev, cy + ev
        area = (x1 - x0) * (y1 - y0)
        texels[k] = 4 if periodic else 36
        inx, xl, xh = _within(x0, x1, w0t, periodic)
        iny, yl, yh = _within(y0, y1, h0t, periodic)
        if inx and iny:
            # the common case: four table values per channel, their setup shared by the channels
            il, al = _f_axis(xl, w0t)
            ih, ah = _f_axis(xh, w0t)
            jl, bl = _f_axis(yl, h0t)
            jh_, bh = _f_axis(yh, h0t)
            for ch in range(nc):
                s = (_f_at(t, ih, ah, jh_, bh, ch) - _f_at(t, il, al, jh_, bh, ch)
                     - _f_at(t, ih, ah, jl, bl, ch) + _f_at(t, il, al, jl, bl, ch))
                px[ch] = offset[ch] + s / area
            write_pixel(out, p, px, nc)
            continue
        for ch in range(nc):
            if periodic:
                s = _box_periodic(t, x0, x1, y0, y1, ch)
            else:
                s = _box_clamped(t, x0, x1, y0, y1, ch, mode == BORDER, border)
            px[ch] = offset[ch] + s / area
        write_pixel(out, p, px, nc)


@njit(parallel=True, **KERNEL)
def _sat_kernel(t, offset, nc, uv_image, jac, idx, jw, jh, w0, h0, mode, border, image, texels):
    n = idx.shape[0]
    for c in prange(n_chunks(n)):
        _sat_rows(c * CHUNK, min(n, (c + 1) * CHUNK), t, offset, nc, uv_image, jac, idx, jw, jh, w0, h0, mode, border, image, texels)


def _shade(texture, uv_image, jac, idx, jw, jh, image, options, diagnostics):  # (a box has no options)
    sat = table_for(texture)
    texels = np.empty(len(idx), dtype=np.int64)
    _sat_kernel(sat.table, sat.offset, texture.channels, uv_image, jac, idx, jw, jh, float(texture.width), float(texture.height),
                texture.wrap_code, texture.border_linear - sat.offset, image, texels)
    if diagnostics is not None:
        diagnostics.update(texels=texels)


def table_for(texture) -> SummedAreaTable:
    """The texture's summed-area table, built once and kept with the texture."""
    return texture.sat()


def sample(texture, uv, jacobian, *, options=None, diagnostics=None) -> np.ndarray:
    """Box averages over each footprint's bounding rectangle; uv (N, 2), J (N, 2, 2) in texels.

    ``diagnostics``, if a dict, receives ``texels`` (table entries read per channel) per pixel.
    ``options`` are accepted and unused (the box has no level of detail).
    """
    return sample_on_row(_shade, texture, uv, jacobian, options, diagnostics)[0]


def shade_pixels(texture, fragments, idx, image, options, diagnostics=None) -> bool:
    """The renderer's fused pass (`aliasing.filters._common.shade_fused`); False where it does not apply."""
    return shade_fused(_shade, texture, fragments, idx, image, options, diagnostics)


DESCRIPTOR = FilterDescriptor(
    "sat", sample, reads=frozenset({"footprint", "sat"}), storage="~2 (float64 table)", cost=3.0, diagnostics=("texels",),
    shade=shade_pixels, compile_cost=9.0, citation="Crow 1984", summary="Crow's summed-area table: exact box average over the footprint's bounding rectangle",
    honours=("derivatives",))
