"""Shared pieces of the filter kernels: input checks, the texel read, and the point and bilinear
lookups every level-based filter builds on (their rules are documented in `aliasing.filters.point`
and `aliasing.filters.bilinear`, whose ``sample`` they implement)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from aliasing.errors import FilterError
from aliasing.footprint import texel_jacobian
from aliasing.raster.fragments import JacobianTerms
from aliasing.raster.interpolate import uv_jacobian_at
from aliasing.texture.wrap import CLAMP, MIRROR, REPEAT, texel_coordinate, wrap_index, wrap_index_select

#: Largest |texel coordinate| a lookup accepts: 2^51, where a double still resolves half a texel.
MAX_TEXEL_COORD = float(2**51)
#: Largest Jacobian entry (texels per pixel) a public lookup uses: a wider footprint is scaled down
#: to it, its shape kept (`check_inputs`).
MAX_FOOTPRINT = float(2**32)

__all__ = ["check_inputs", "fused_applies", "sample_on_row", "shade_fused", "flat_views", "write_pixel", "texel", "texel_flat", "point_setup", "point_lookup", "bilinear_setup", "bilinear_weights", "bilinear_combine", "corner_offsets", "bilinear_at", "bilinear_lookup"]




def _extent(a) -> float:
    """max |a|, NaN if ``a`` holds a NaN and inf if it holds an inf: two reductions without a
    temporary (``np.isfinite`` and ``np.abs`` each made one: 3.6 ms of a million random lookups)."""
    if not a.size:
        return 0.0
    hi, lo = float(a.max()), float(a.min())  # numpy's max and min propagate NaN
    return max(hi, -lo) if hi == hi and lo == lo else math.nan


def check_inputs(texture, uv, jacobian, *, footprint: bool = True):
    """Validate and convert the arguments of a filter's ``sample``: uv (N, 2), J (N, 2, 2).

    ``footprint=False`` (filters that ignore the Jacobian): a missing one stays None instead of
    an (N, 2, 2) array of zeros (32 MB and a finiteness scan per million lookups).

    A pixel's Jacobian with an entry beyond `MAX_FOOTPRINT` (2^32 texels per pixel) is scaled down
    to it, shape and orientation kept (a copy: the caller's array is not changed). Why: past
    about 3e19 texels the lookups' offsets overflow int64 (supersample read past its texture:
    values of 1e78 from texels in [0, 1]) and past about 1e154 J's squares overflow (NaN in aniso,
    sat). The result does not move: a 2^32-texel footprint spans the largest texture (32768 a
    side) 2^17 times, so what a filter makes of it is already the limit of any larger one (a MIP
    filter's coarsest level, the border colour or the clamped edges a box over the plane
    averages, to 2^-17 of the contrast; N^2 supersamples spread over 2^17 periods)."""
    uv = np.asarray(uv, dtype=np.float64)
    if uv.ndim != 2 or uv.shape[1] != 2:
        raise FilterError(f"uv must have shape (N, 2), got {uv.shape}")
    extent = _extent(uv)
    if math.isfinite(extent) and extent * max(texture.width, texture.height) >= MAX_TEXEL_COORD:
        # beyond 2^51 texels a texel coordinate has no fraction left (a footprint's box there has
        # zero area: 0/0 in the kernels, which do not test their divisors)
        raise FilterError(f"uv holds coordinates beyond +-{MAX_TEXEL_COORD / max(texture.width, texture.height):.3g} "
                          f"(2^51 texels of this {texture.width} x {texture.height} texture), where no sub-texel position is left; "
                          "reduce them by whole periods (the wrap mode repeats the texture) or clamp them")
    if jacobian is None:
        if not footprint:
            if not math.isfinite(extent):
                raise FilterError("uv holds NaN or inf; texture coordinates must be finite")
            return np.ascontiguousarray(uv), None
        jacobian = np.zeros((len(uv), 2, 2))
    jacobian = np.asarray(jacobian, dtype=np.float64)
    if jacobian.shape != (len(uv), 2, 2):
        raise FilterError(f"jacobian must have shape (N, 2, 2) = ({len(uv)}, 2, 2) texels per pixel, got {jacobian.shape}")
    if not math.isfinite(extent):
        raise FilterError("uv holds NaN or inf; texture coordinates must be finite")
    jextent = _extent(jacobian)
    if not math.isfinite(jextent):
        raise FilterError("jacobian holds NaN or inf; footprints must be finite")
    if jextent > MAX_FOOTPRINT:  # (only then: the common case pays the one extent above)
        big = np.abs(jacobian).reshape(len(jacobian), 4).max(axis=1)
        jacobian = jacobian * (MAX_FOOTPRINT / np.maximum(big, MAX_FOOTPRINT))[:, None, None]
    return np.ascontiguousarray(uv), np.ascontiguousarray(jacobian)


def fast_wrap(texture, w: int, h: int) -> bool:
    """Whether lookups in a w x h level of ``texture`` wrap without a branch (`wrap_index_select`):
    clamp, or repeat or mirror of powers of two on both sides (border: no)."""
    mode = texture.wrap_code
    return mode == CLAMP or (mode in (REPEAT, MIRROR) and w & (w - 1) == 0 and h & (h - 1) == 0)


def fused_applies(texture, fragments, image, options) -> bool:
    """Whether a filter's fused pass can shade from ``fragments`` into ``image``: the texture's
    channels fit the image, the fragments carry the uv Jacobian, and derivatives are exact (quad
    derivatives need helper pixels the fragments do not hold)."""
    return texture.channels <= image.shape[2] and fragments.jacobian_terms is not None and options.derivatives == "exact"


def sample_on_row(body, texture, uv, jacobian, options, diagnostics):
    """A filter's public ``sample`` through its fused pass's one body: ``body(texture, uv_image,
    jac, idx, jw, jh, image, options, diagnostics)`` run on a 1 x N "image" with the Jacobian
    already in texels (scale 1, `JacobianTerms.explicit`: ``jac`` the terms' kernel tuple), so
    the public lookup equals the fused one by construction.
    Returns (colours (N, C), what ``body`` returns)."""
    uv, jac = check_inputs(texture, uv, jacobian)
    n = len(uv)
    out = np.empty((1, n, texture.channels))
    res = body(texture, uv.reshape(1, n, 2), JacobianTerms.explicit(jac).args(), np.arange(n, dtype=np.int64), 1.0, 1.0, out, options,
               diagnostics)
    return out[0], res


def shade_fused(body, texture, fragments, idx, image, options, diagnostics) -> bool:
    """A filter's fused pass: ``body`` (`sample_on_row`'s) writes ``image`` at the flat pixel
    indices ``idx`` with uv and the Jacobian read in place from the fragments (no gathered
    arrays, the Jacobian made from its terms and scaled to texels on the fly); False, doing nothing, where
    `fused_applies` says it does not apply."""
    if not fused_applies(texture, fragments, image, options):
        return False
    fragments.check_current()  # (its per-pixel triangles must be its own: the kernels do not check bounds)
    body(texture, fragments.uv, fragments.jacobian_terms.args(), idx, float(texture.width), float(texture.height), image, options, diagnostics)
    return True


@njit(cache=True, inline="always")
def pixel_jacobian(jac, uv, p, jw, jh):
    """J (j00, j01, j10, j11) in texels per pixel at flat pixel p: the exact uv Jacobian made from
    the terms ``jac`` (`JacobianTerms.args`) and the pixel's uv (``uv`` the flat (P, 2) view),
    the u row times jw, the v row times jh. Every footprint filter's kernels read J this way."""
    a, b, c, d = uv_jacobian_at(jac, uv, p)
    return texel_jacobian(a, b, c, d, jw, jh)


@njit(cache=True, inline="always")
def texel(tex, ii, jj, ch, border):
    """Texel at already-wrapped indices (column ii, row jj); -1 in either means the border colour.
    Read with unsigned indices, as every pixel, texel and channel index of the filter kernels
    (`aliasing.jit`: a signed index costs a wrap-around test for negative values)."""
    if ii < 0 or jj < 0:
        return border[ch]
    return np.float64(tex[np.uint64(jj), np.uint64(ii), np.uint64(ch)])


@njit(cache=True, inline="always")
def flat_views(uv_image, image):
    """A fused pass's flat views, made once per range of pixels: uv (H W, 2), the image (H W, C')
    and a 4-channel accumulator (textures have at most 4 channels). Per pixel, ``image[r, c]``
    would be a new reference-counted view and r, c an integer division."""
    return uv_image.reshape(-1, 2), image.reshape(-1, image.shape[2]), np.zeros(4)


@njit(cache=True, inline="always")
def write_pixel(out, p, acc, nc):
    """out[p] = acc[:nc] (`flat_views`' image); a grey texture (nc = 1) fills every channel."""
    up = np.uint64(p)
    for ch in range(out.shape[1]):
        out[up, np.uint64(ch)] = acc[np.uint64(ch if ch < nc else 0)]


@njit(cache=True, inline="always")
def texel_flat(buf, base, w, ii, jj, nc, ch, border):
    """`texel` of a level stored row-major from ``buf[base]`` (w texels wide, nc channels): the
    packed pyramids' read by index, without a per-lookup (h, w, C) view of the level (each view
    is a reference-counted array object: a 1024^2 trilinear frame spent about half its shading
    time making them, 39-70 ms against 22-40 ms for this, paired runs on the 2-core machine)."""
    if ii < 0 or jj < 0:
        return border[ch]
    return np.float64(buf[np.uint64(base + (jj * w + ii) * nc + ch)])


@njit(cache=True, inline="always")
def point_setup(u, v, w, h, mode):
    """Wrapped texel indices (i, j) of the point sample at (u, v) in a w x h level:
    `aliasing.filters.point`'s rule (GL NEAREST)."""
    return wrap_index(np.int64(math.floor(u * w)), w, mode), wrap_index(np.int64(math.floor(v * h)), h, mode)


@njit(cache=True, inline="always")
def point_lookup(tex, u, v, mode, border, out):
    """Point sample at (u, v) into ``out`` (C,): `aliasing.filters.point`'s rule (GL NEAREST)."""
    i, j = point_setup(u, v, tex.shape[1], tex.shape[0], mode)
    for ch in range(tex.shape[2]):
        out[ch] = texel(tex, i, j, ch, border)


@njit(cache=True, inline="always")
def texel_cell(u, v, w, h):
    """The cell of texel centres around (u, v) in a w x h level: its corner (i, j) = floor of the
    texel coordinates (`texel_coordinate`), unwrapped, and the fractions (a, b) of the bilinear formula."""
    x = texel_coordinate(u, w)
    y = texel_coordinate(v, h)
    fi = math.floor(x)
    fj = math.floor(y)
    return np.int64(fi), np.int64(fj), x - fi, y - fj


@njit(cache=True, inline="always")
def bilinear_setup(u, v, w, h, mode):
    """Wrapped texel indices (i0, i1, j0, j1) and fractions (a, b) of the bilinear formula at (u, v)
    in a w x h level; computed once per lookup and shared by all channels."""
    i, j, a, b = texel_cell(u, v, w, h)
    return wrap_index(i, w, mode), wrap_index(i + 1, w, mode), wrap_index(j, h, mode), wrap_index(j + 1, h, mode), a, b


@njit(cache=True, inline="always")
def bilinear_weights(a, b):
    """The bilinear formula's four weights (1-a)(1-b), a(1-b), (1-a)b, ab of T[i,j], T[i+1,j], T[i,j+1], T[i+1,j+1]."""
    return (1.0 - a) * (1.0 - b), a * (1.0 - b), (1.0 - a) * b, a * b


@njit(cache=True, inline="always")
def bilinear_combine(tex, i0, i1, j0, j1, a, b, ch, border):
    """T(u, v) = (1-a)(1-b) T[i,j] + a(1-b) T[i+1,j] + (1-a) b T[i,j+1] + a b T[i+1,j+1]."""
    w00, w10, w01, w11 = bilinear_weights(a, b)
    return (w00 * texel(tex, i0, j0, ch, border) + w10 * texel(tex, i1, j0, ch, border)
            + w01 * texel(tex, i0, j1, ch, border) + w11 * texel(tex, i1, j1, ch, border))


@njit(cache=True, inline="always")
def corner_offsets(base, w, nc, i0, i1, j0, j1):
    """Unsigned offsets of the four texels (i0, j0), (i1, j0), (i0, j1), (i1, j1) in a level stored
    row-major from ``buf[base]`` (w texels wide, nc channels), computed once per lookup for all
    channels; none of the indices may be -1 (the border colour: `texel_flat` reads those)."""
    unc = np.uint64(nc)
    ub = np.uint64(base)
    r0 = j0 * w
    r1 = j1 * w
    return (ub + np.uint64(r0 + i0) * unc, ub + np.uint64(r0 + i1) * unc,
            ub + np.uint64(r1 + i0) * unc, ub + np.uint64(r1 + i1) * unc)


@njit(cache=True, inline="always")
def bilinear_offsets(u, v, w, h, base, nc, mode):
    """`bilinear_setup`, `bilinear_weights` and `corner_offsets` of the lookup at (u, v) in a w x h
    level stored from ``buf[base]`` with nc channels, where the wrap needs no branch (`fast_wrap`):
    the four texels' offsets and weights (o00, o10, o01, o11, w00, w10, w01, w11), the same
    values. The wrap is `wrap_index_select`'s: a loop over lookups of these compiles to vector
    code (the vector paths of `aliasing.filters._fused` and `_mip`)."""
    i, j, a, b = texel_cell(u, v, w, h)
    w00, w10, w01, w11 = bilinear_weights(a, b)
    o00, o10, o01, o11 = corner_offsets(base, w, nc, wrap_index_select(i, w, mode), wrap_index_select(i + 1, w, mode),
                                        wrap_index_select(j, h, mode), wrap_index_select(j + 1, h, mode))
    return o00, o10, o01, o11, w00, w10, w01, w11


@njit(cache=True, inline="always")
def bilinear_at(buf, o00, o10, o01, o11, w00, w10, w01, w11, ch):
    """Channel ch of the weighted four texels at `corner_offsets`: the bilinear sum, same order."""
    c = np.uint64(ch)
    return (w00 * np.float64(buf[o00 + c]) + w10 * np.float64(buf[o10 + c])
            + w01 * np.float64(buf[o01 + c]) + w11 * np.float64(buf[o11 + c]))


@njit(cache=True, inline="always")
def bilinear_lookup(tex, u, v, mode, border, out):
    """Bilinear sample at (u, v) into ``out`` (C,): `aliasing.filters.bilinear`'s formula."""
    i0, i1, j0, j1, a, b = bilinear_setup(u, v, tex.shape[1], tex.shape[0], mode)
    for ch in range(tex.shape[2]):
        out[ch] = bilinear_combine(tex, i0, i1, j0, j1, a, b, ch, border)
