"""The compiled MIP lookup shared by `mip_nearest` and `trilinear`: bilinear in packed levels."""

from __future__ import annotations

import math
from functools import partial

import numpy as np
from numba import njit, prange

from aliasing.filters._common import bilinear_at, bilinear_offsets, bilinear_setup, bilinear_weights, corner_offsets, fast_wrap, pixel_jacobian, sample_on_row, shade_fused, texel_flat
from aliasing.jit import CHUNK, KERNEL, n_chunks
from aliasing.filters.lod import LOD_RULE_CODES, lambda_of, rho_of
from aliasing.filters.options import FilterOptions

__all__ = ["sample_mip", "shade_pixels_mip", "level_setup", "level_channel", "bilinear_in_level", "linear_levels", "nearest_level", "top_level", "levels_read"]


@njit(cache=True, inline="always")
def level_setup(off, widths, heights, k, u, v, mode, weight):
    """The bilinear lookup at (u, v) in level k of a packed pyramid, once for all channels: (base,
    w, i0, i1, j0, j1, w00, w10, w01, w11), the bilinear weights times ``weight``
    (`level_channel` reads each channel)."""
    w = widths[k]
    i0, i1, j0, j1, a, b = bilinear_setup(u, v, w, heights[k], mode)
    w00, w10, w01, w11 = bilinear_weights(a, b)
    return off[k], w, i0, i1, j0, j1, w00 * weight, w10 * weight, w01 * weight, w11 * weight


@njit(cache=True, inline="always")
def level_channel(buf, base, w, nc, i0, i1, j0, j1, w00, w10, w01, w11, ch, border):
    """Channel ch of a `level_setup` lookup, the bilinear sum read by index (`texel_flat`; corner
    offsets once per lookup where no texel is the border). Returned rather than added into an
    array: a loop writing each pixel from these values straight into the image was measured 2x
    faster (mip_nearest, paired runs) than one whose inlined helper added into a scratch array."""
    if i0 < 0 or i1 < 0 or j0 < 0 or j1 < 0:  # a border texel: read one by one
        return (w00 * texel_flat(buf, base, w, i0, j0, nc, ch, border) + w10 * texel_flat(buf, base, w, i1, j0, nc, ch, border)
                + w01 * texel_flat(buf, base, w, i0, j1, nc, ch, border) + w11 * texel_flat(buf, base, w, i1, j1, nc, ch, border))
    o00, o10, o01, o11 = corner_offsets(base, w, nc, i0, i1, j0, j1)
    return bilinear_at(buf, o00, o10, o01, o11, w00, w10, w01, w11, ch)


@njit(**KERNEL)
def bilinear_in_level(buf, off, widths, heights, nc, k, u, v, mode, border):
    """The bilinear lookup at (u, v) in level k of a packed pyramid as four channel values (those
    past nc are 0): EWA's fallbacks (a function of its own, not inlined, as they are rare; the
    per-pixel loops use `level_setup` and `level_channel` directly)."""
    base, w, i0, i1, j0, j1, w00, w10, w01, w11 = level_setup(off, widths, heights, k, u, v, mode, 1.0)
    c0 = level_channel(buf, base, w, nc, i0, i1, j0, j1, w00, w10, w01, w11, 0, border)
    c1 = level_channel(buf, base, w, nc, i0, i1, j0, j1, w00, w10, w01, w11, 1, border) if nc > 1 else 0.0
    c2 = level_channel(buf, base, w, nc, i0, i1, j0, j1, w00, w10, w01, w11, 2, border) if nc > 2 else 0.0
    c3 = level_channel(buf, base, w, nc, i0, i1, j0, j1, w00, w10, w01, w11, 3, border) if nc > 3 else 0.0
    return c0, c1, c2, c3


@njit(cache=True, inline="always")
def _rgb_in_level(buf, base, w, i0, i1, j0, j1, w00, w10, w01, w11):
    """The three channels of a `level_setup` lookup in an RGB level where no texel is the border:
    the corner offsets once, then the bilinear sum per channel (`bilinear_at`, the same sums as
    `level_channel`'s). The MIP loops' RGB-into-RGB paths, written without a channel loop."""
    o00, o10, o01, o11 = corner_offsets(base, w, 3, i0, i1, j0, j1)
    return (bilinear_at(buf, o00, o10, o01, o11, w00, w10, w01, w11, 0), bilinear_at(buf, o00, o10, o01, o11, w00, w10, w01, w11, 1),
            bilinear_at(buf, o00, o10, o01, o11, w00, w10, w01, w11, 2))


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


@njit(**KERNEL)
def _pixel_lod_rows(k0, k1, jac, uv, idx, w0, h0, rule, bias, min_lod, max_lod, q, lam):
    # rho of the range first, then its logarithms in a second loop over the range (in cache):
    # with the log2 call in the loop that gathers the Jacobian this pass took 1.20x longer (6.39
    # against 5.31 ms, the 1024^2 example frame, paired); the same values either way
    for k in range(np.uint64(k0), np.uint64(k1)):
        p = np.uint64(idx[k])
        j00, j01, j10, j11 = pixel_jacobian(jac, uv, p, w0, h0)
        lam[k] = rho_of(j00, j01, j10, j11, rule, 1.0)
    # (a loop of its own, without the running maximum: a reduction keeps LLVM from making it
    # vector code; lambda_of's log2 has no call or branch so that it can)
    for k in range(np.uint64(k0), np.uint64(k1)):
        lam[k] = min(lambda_of(lam[k], bias, min_lod, max_lod), q)
    top = -math.inf
    for k in range(np.uint64(k0), np.uint64(k1)):
        top = max(top, lam[k])
    return top


@njit(parallel=True, **KERNEL)
def _pixel_lods(jac, uv_image, idx, w0, h0, rule, bias, min_lod, max_lod, q, lam, tops):
    """lambda (clamped to q) for flat pixel indices straight from the uv Jacobian's terms and the
    (H, W, 2) uv buffer, scaled to texels per pixel on the fly: no (N, 2, 2) copy. ``tops[c]``: the largest
    lambda of range c (the frame's coarsest level without another pass over lambda: numpy's max
    of a 1024^2 frame's lambda, single-threaded, was 0.3 ms of a 17 ms frame)."""
    uv = uv_image.reshape(-1, 2)
    n = idx.shape[0]
    for c in prange(n_chunks(n)):
        tops[c] = _pixel_lod_rows(c * CHUNK, min(n, (c + 1) * CHUNK), jac, uv, idx, w0, h0, rule, bias, min_lod, max_lod, q, lam)


@njit(**KERNEL)
def _mip_pixel_rows(k0, k1, buf, off, widths, heights, nc, uv_image, idx, lam, mode, border, nearest, image):
    q = off.shape[0] - 1
    uv = uv_image.reshape(-1, 2)
    out = image.reshape(-1, image.shape[2])
    n_out = out.shape[1]
    # one loop per rule, the choice made once per range rather than per pixel; each pixel written
    # straight from the levels' values, with unsigned indices (`aliasing.jit`)
    if nearest:
        for k in range(np.uint64(k0), np.uint64(k1)):
            p = np.uint64(idx[k])
            base, w, i0, i1, j0, j1, w00, w10, w01, w11 = level_setup(off, widths, heights, nearest_level(lam[k], q), uv[p, 0], uv[p, 1], mode, 1.0)
            if i0 < 0 or i1 < 0 or j0 < 0 or j1 < 0:  # a border texel
                for ch in range(nc):
                    out[p, np.uint64(ch)] = level_channel(buf, base, w, nc, i0, i1, j0, j1, w00, w10, w01, w11, ch, border)
            else:  # the offsets hoisted out of the channel loop by hand: 1.08-1.17x (paired), and an
                # RGB texture into an RGB image (every frame's) written without a channel loop: 1.07x
                if nc == 3 and n_out == 3:
                    c0, c1, c2 = _rgb_in_level(buf, base, w, i0, i1, j0, j1, w00, w10, w01, w11)
                    out[p, 0], out[p, 1], out[p, 2] = c0, c1, c2
                    continue
                o00, o10, o01, o11 = corner_offsets(base, w, nc, i0, i1, j0, j1)
                for ch in range(nc):
                    out[p, np.uint64(ch)] = bilinear_at(buf, o00, o10, o01, o11, w00, w10, w01, w11, ch)
            for ch in range(nc, n_out):
                out[p, np.uint64(ch)] = out[p, 0]
    else:
        for k in range(np.uint64(k0), np.uint64(k1)):
            p = np.uint64(idx[k])
            u = uv[p, 0]
            v = uv[p, 1]
            d1, d2, f = linear_levels(lam[k], q)
            # the trilinear blend (1 - f) level d1 + f level d2; level d1 alone where f = 0
            base, w, i0, i1, j0, j1, w00, w10, w01, w11 = level_setup(off, widths, heights, d1, u, v, mode, 1.0 - f)
            if f == 0.0 and nc == 3 and n_out == 3 and min(min(i0, i1), min(j0, j1)) >= 0:
                # one level (magnified or clamped: a third of the example frame): its lookup alone,
                # 1.00-1.29x for the pass (paired), now that the wrap does not branch
                c0, c1, c2 = _rgb_in_level(buf, base, w, i0, i1, j0, j1, w00, w10, w01, w11)
                out[p, 0], out[p, 1], out[p, 2] = c0, c1, c2
                continue
            base2, w2, i02, i12, j02, j12, x00, x10, x01, x11 = level_setup(off, widths, heights, d2, u, v, mode, f)
            if nc == 3 and n_out == 3 and min(min(min(i0, i1), min(j0, j1)), min(min(i02, i12), min(j02, j12))) >= 0:
                # RGB into RGB, no border texel: both levels' offsets once, no channel loop: 1.06x
                # paired; offsets hoisted in front of a channel loop were 0.88-0.94x. With a repeat
                # wrap without branches (`wrap_index`), trilinear pixels took 19.4-24.4 ms against
                # 23.2-29.7 (1.20x, the 1024^2 example frame, paired)
                a0, a1, a2 = _rgb_in_level(buf, base, w, i0, i1, j0, j1, w00, w10, w01, w11)
                b0, b1, b2 = _rgb_in_level(buf, base2, w2, i02, i12, j02, j12, x00, x10, x01, x11)
                out[p, 0], out[p, 1], out[p, 2] = a0 + b0, a1 + b1, a2 + b2
                continue
            if f > 0.0:
                for ch in range(nc):
                    out[p, np.uint64(ch)] = (level_channel(buf, base, w, nc, i0, i1, j0, j1, w00, w10, w01, w11, ch, border)
                                             + level_channel(buf, base2, w2, nc, i02, i12, j02, j12, x00, x10, x01, x11, ch, border))
            else:
                for ch in range(nc):
                    out[p, np.uint64(ch)] = level_channel(buf, base, w, nc, i0, i1, j0, j1, w00, w10, w01, w11, ch, border)
            for ch in range(nc, n_out):
                out[p, np.uint64(ch)] = out[p, 0]


#: Pixels per block of the MIP loops' vector path (`_mip_block_rows`): its set-up arrays fit in
#: the first-level cache.
BLOCK = 64


@njit(cache=True, inline="always")
def _offsets_in(w, h, base, u, v, mode, weight):
    """`level_setup` in an RGB level of size w x h at ``base`` where the wrap needs no branch
    (`bilinear_offsets`): the four texels' offsets and their weights times ``weight``."""
    o00, o10, o01, o11, w00, w10, w01, w11 = bilinear_offsets(u, v, w, h, base, 3, mode)
    return o00, o10, o01, o11, w00 * weight, w10 * weight, w01 * weight, w11 * weight


@njit(cache=True, inline="always")
def _uniform_setup(n, off, widths, heights, d1, d2, U, V, F, mode, nearest, O, W):
    """The block's set-up where every pixel reads the same level(s) d1 (and d2): the levels'
    sizes and offsets loop constants, every other value read from and written to the block's
    arrays in order; with ``nearest`` a constant, a loop LLVM makes vector code of."""
    w1, h1, b1 = widths[d1], heights[d1], off[d1]
    w2, h2, b2 = widths[d2], heights[d2], off[d2]
    for t in range(np.uint64(n)):
        u = U[t]
        v = V[t]
        f = 0.0 if nearest else F[t]
        O[0, t], O[1, t], O[2, t], O[3, t], W[0, t], W[1, t], W[2, t], W[3, t] = _offsets_in(w1, h1, b1, u, v, mode, 1.0 - f)
        if not nearest:
            O[4, t], O[5, t], O[6, t], O[7, t], W[4, t], W[5, t], W[6, t], W[7, t] = _offsets_in(w2, h2, b2, u, v, mode, f)


@njit(cache=True, inline="always")
def _mixed_setup(n, off, widths, heights, D, U, V, F, mode, nearest, O, W):
    """The block's set-up where its pixels read different levels (D[t] = 64 d1 + d2)."""
    for t in range(np.uint64(n)):
        d1 = D[t] >> 6
        f = 0.0 if nearest else F[t]
        O[0, t], O[1, t], O[2, t], O[3, t], W[0, t], W[1, t], W[2, t], W[3, t] = _offsets_in(
            widths[d1], heights[d1], off[d1], U[t], V[t], mode, 1.0 - f)
        if not nearest:
            d2 = D[t] & 63
            O[4, t], O[5, t], O[6, t], O[7, t], W[4, t], W[5, t], W[6, t], W[7, t] = _offsets_in(
                widths[d2], heights[d2], off[d2], U[t], V[t], mode, f)


@njit(**KERNEL)
def _mip_block_rows(k0, k1, buf, off, widths, heights, uv_image, idx, lam, mode, nearest, image):
    """`_mip_pixel_rows` for an RGB texture into an RGB image, the wrap one of
    `fast_wrap`'s (no border texel), per block of BLOCK pixels: (1) each pixel's uv and
    level(s) gathered into the block's arrays, (2) the texel offsets and weights, in a loop
    with no branch and no gather where the block reads one level (or pair), which LLVM makes
    vector code of, (3) the texel reads and the bilinear sums (`bilinear_at`, the same order). The
    same values as `_mip_pixel_rows`: a level's sum alone where the blend's weight f is 0, else
    both levels' sums added."""
    q = off.shape[0] - 1
    uv = uv_image.reshape(-1, 2)
    out = image.reshape(-1, 3)
    P = np.empty(BLOCK, np.uint64)
    D = np.empty(BLOCK, np.int64)
    U = np.empty(BLOCK)
    V = np.empty(BLOCK)
    F = np.zeros(BLOCK)
    O = np.empty((8, BLOCK), np.uint64)
    W = np.empty((8, BLOCK))
    for s in range(k0, k1, BLOCK):
        n = min(BLOCK, k1 - s)
        lo, hi = np.int64(1 << 20), np.int64(-1)
        for t in range(np.uint64(n)):
            k = np.uint64(s) + t
            p = np.uint64(idx[k])
            P[t] = p
            U[t] = uv[p, 0]
            V[t] = uv[p, 1]
            if nearest:
                d = nearest_level(lam[k], q) * 64
            else:
                d1, d2, F[t] = linear_levels(lam[k], q)
                d = d1 * 64 + d2
            D[t] = d
            lo = min(lo, d)
            hi = max(hi, d)
        # one level (pair) for the whole block: a loop of vector code, the rule a constant in each copy
        if lo == hi and nearest:
            _uniform_setup(n, off, widths, heights, lo >> 6, lo & 63, U, V, F, mode, True, O, W)
        elif lo == hi:
            _uniform_setup(n, off, widths, heights, lo >> 6, lo & 63, U, V, F, mode, False, O, W)
        else:
            _mixed_setup(n, off, widths, heights, D, U, V, F, mode, nearest, O, W)
        for t in range(np.uint64(n)):
            p = P[t]
            c0 = bilinear_at(buf, O[0, t], O[1, t], O[2, t], O[3, t], W[0, t], W[1, t], W[2, t], W[3, t], 0)
            c1 = bilinear_at(buf, O[0, t], O[1, t], O[2, t], O[3, t], W[0, t], W[1, t], W[2, t], W[3, t], 1)
            c2 = bilinear_at(buf, O[0, t], O[1, t], O[2, t], O[3, t], W[0, t], W[1, t], W[2, t], W[3, t], 2)
            if not nearest and F[t] != 0.0:
                c0 += bilinear_at(buf, O[4, t], O[5, t], O[6, t], O[7, t], W[4, t], W[5, t], W[6, t], W[7, t], 0)
                c1 += bilinear_at(buf, O[4, t], O[5, t], O[6, t], O[7, t], W[4, t], W[5, t], W[6, t], W[7, t], 1)
                c2 += bilinear_at(buf, O[4, t], O[5, t], O[6, t], O[7, t], W[4, t], W[5, t], W[6, t], W[7, t], 2)
            out[p, 0], out[p, 1], out[p, 2] = c0, c1, c2


@njit(parallel=True, **KERNEL)
def _mip_blocks(buf, off, widths, heights, uv_image, idx, lam, mode, nearest, image):
    n = idx.shape[0]
    for c in prange(n_chunks(n)):
        _mip_block_rows(c * CHUNK, min(n, (c + 1) * CHUNK), buf, off, widths, heights, uv_image, idx, lam, mode, nearest, image)


def _vector_path(texture, widths, heights, image) -> bool:
    """Whether `_mip_blocks` applies: an RGB texture into an RGB image, every packed level's
    wrap without a branch (`fast_wrap`)."""
    return texture.channels == 3 and image.shape[2] == 3 and all(fast_wrap(texture, int(w), int(h)) for w, h in zip(widths, heights))


@njit(parallel=True, **KERNEL)
def _mip_pixels(buf, off, widths, heights, nc, uv_image, idx, lam, mode, border, nearest, image):
    n = idx.shape[0]
    for c in prange(n_chunks(n)):
        _mip_pixel_rows(c * CHUNK, min(n, (c + 1) * CHUNK), buf, off, widths, heights, nc, uv_image, idx, lam, mode, border, nearest,
                        image)


def top_level(lam_max: float, q: int) -> int:
    """The coarsest level a blend between floor(lambda) and floor(lambda) + 1 reads: none beyond
    the base when nothing minifies (lambda <= 0)."""
    if not lam_max > 0.0:
        return 0
    return min(q, int(math.floor(lam_max)) + 1)


def _shade_mip(texture, uv_image, jac, idx, jw, jh, image, options, diagnostics, *, nearest: bool):
    """The one body of `sample_mip` and `shade_pixels_mip` (`aliasing.filters._common.sample_on_row`,
    `shade_fused`): lambda from the uv Jacobian's terms (`JacobianTerms`) scaled by (jw, jh) in place, then the
    lookups written into ``image`` at the flat pixel indices ``idx``. Only the levels the frame
    touches (up to the coarsest lambda asks for) are built. Returns lambda."""
    pyr = texture.mip(options.linear_light)
    q = pyr.n_levels - 1
    lam = np.empty(len(idx))
    tops = np.empty(n_chunks(len(idx)))
    _pixel_lods(jac, uv_image, idx, jw, jh, LOD_RULE_CODES[options.lod_rule], options.lod_bias, options.min_lod, options.max_lod, float(q), lam, tops)
    buf, off, widths, heights = _packed_for(pyr, tops, nearest)
    if _vector_path(texture, widths, heights, image):
        _mip_blocks(buf, off, widths, heights, uv_image, idx, lam, texture.wrap_code, nearest, image)
    else:
        _mip_pixels(buf, off, widths, heights, texture.channels, uv_image, idx, lam, texture.wrap_code, texture.border_linear, nearest, image)
    _diagnose(diagnostics, lam, q, nearest)
    return lam


def sample_mip(texture, uv, jacobian, options, *, nearest: bool, diagnostics=None):
    """Shared body of `mip_nearest.sample` and `trilinear.sample`; returns (colours, lambda).

    ``diagnostics``, if a dict, receives ``lod`` (lambda, clamped) and ``texels`` (texels read).
    One compiled MIP kernel serves this and the renderer's fused pass (`_shade_mip`).
    """
    return sample_on_row(partial(_shade_mip, nearest=nearest), texture, uv, jacobian, options or FilterOptions(), diagnostics)


def _packed_for(pyr, tops, nearest):
    """The packed levels up to the coarsest one the largest lambda in ``tops`` asks for (only
    those are built)."""
    q = pyr.n_levels - 1
    if not len(tops):
        return pyr.packed(0)
    lam_max = float(tops.max())
    return pyr.packed(int(nearest_level(lam_max, q)) if nearest else top_level(lam_max, q))


def levels_read(lam, q) -> np.ndarray:
    """How many MIP levels a blend at ``lam`` reads (`linear_levels`): 2 where lambda falls
    strictly between two levels, else 1; the filters' "texels read" diagnostics count from it."""
    lam = np.asarray(lam)
    return np.where((lam > 0) & (lam < q) & (lam != np.floor(lam)), 2, 1)


def _diagnose(diagnostics, lam, q, nearest):
    if diagnostics is not None:
        diagnostics.update(lod=lam, texels=4 * (np.ones(len(lam), np.int64) if nearest else levels_read(lam, q)))


def shade_pixels_mip(texture, fragments, idx, image, options, *, nearest: bool, diagnostics=None) -> bool:
    """The renderer's fused MIP pass: ``image[pixel]`` = the trilinear (or nearest-level) lookup
    for flat pixel indices ``idx``, the level of detail computed from the fragments' uv Jacobian
    in place (`_shade_mip`, the body `sample_mip` runs too) with no per-pixel Jacobian, uv or
    colour arrays in between. Returns False, doing nothing, where it does not apply (a texture
    with more channels than the image, quad derivatives)."""
    return shade_fused(partial(_shade_mip, nearest=nearest), texture, fragments, idx, image, options, diagnostics)
