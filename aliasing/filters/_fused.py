"""The compiled loops of the footprint-free filters (point, bilinear), one lookup serving both.

``pixels`` shades the flat pixel indices of an (H, W, 3) image straight from the (H, W, 2) uv
buffer, with no intermediate (N, C) arrays (a 1024^2 frame spent 20 ms allocating and copying
them): the renderer's fused pass. ``points``, the public ``sample``, runs the same inlined
lookup over a list of uv. The filter is chosen by an integer switch rather than by passing
the lookup function (measured 2x slower) or closing over it (numba then recompiled the loops in
every process, 1.4-3 s a command)."""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from aliasing.filters._common import (bilinear_at, bilinear_combine, bilinear_offsets, bilinear_setup, bilinear_weights, check_inputs,
                                      corner_offsets, fast_wrap, point_setup, texel_flat)
from aliasing.jit import CHUNK, KERNEL, PREFETCH_AHEAD, n_chunks, prefetch

__all__ = ["POINT", "BILINEAR", "sample", "shade_pixels"]

POINT, BILINEAR = 0, 1


@njit(cache=True, inline="always")
def _prefetch_lookup(kind, buf, w, h, nc, u, v):
    """`prefetch` the rows of texels the lookup at (u, v) will read (its first column's: the pair
    of texels on a row mostly shares a cache line). The texel is the one of (u, v) clamped into
    the texture, without the wrap mode: right for uv in [0, 1], the common case, and a wasted
    but harmless request elsewhere (a prefetch changes no value and never faults). Against the
    lookup's own wrapped setup computed a second time for it, a million random lookups on a 64^2
    texture (in cache, where the arithmetic shows): bilinear 1.05-1.08x, point 1.04-1.26x faster;
    on 1024^2 within the machine's noise (bilinear 0.94-1.04x); the same values (three paired
    runs, the 2-core machine)."""
    half = 0.0 if kind == POINT else 0.5
    x = min(max(u * w - half, 0.0), w - 1.0)
    y = min(max(v * h - half, 0.0), h - 1.0)
    i, j, uw, unc = np.uint64(x), np.uint64(y), np.uint64(w), np.uint64(nc)
    prefetch(buf, (j * uw + i) * unc)
    if kind != POINT:
        prefetch(buf, (min(j + np.uint64(1), np.uint64(h - 1)) * uw + i) * unc)


#: Lookups per block of the public bilinear lookups' vector path (`_bilinear_blocks`): its
#: arrays fit in the first-level cache.
BLOCK = 64


@njit(cache=True, inline="always")
def _bilinear_setup(n, U, V, w, h, nc, mode, O, W):
    """Offsets and weights of a block's lookups from its uv (U, V): a loop without branches or
    gathers (`bilinear_offsets`), which LLVM makes vector code of."""
    for t in range(np.uint64(n)):
        O[0, t], O[1, t], O[2, t], O[3, t], W[0, t], W[1, t], W[2, t], W[3, t] = bilinear_offsets(U[t], V[t], w, h, 0, nc, mode)


@njit(cache=True, inline="always")
def _bilinear_block(s, n, uv, w, h, nc, mode, U, V, O, W):
    """Lookups s, ..., s + n - 1: their uv and set-up into the block's arrays."""
    for t in range(np.uint64(n)):
        k = np.uint64(s) + t
        U[t] = uv[k, 0]
        V[t] = uv[k, 1]
    _bilinear_setup(n, U, V, w, h, nc, mode, O, W)


@njit(cache=True, inline="always")
def _bilinear_blocks(tex, mode, uv, out, k0, k1, nc, n_out):
    """The public ``sample``'s bilinear lookups where the wrap needs no branch (`fast_wrap`), per
    block of BLOCK lookups: the set-up of the next block (`_bilinear_block`, vector code) and
    its texel rows asked for (`aliasing.jit.prefetch`, one per lookup of this block, from the
    offsets it will read), then this block's texel reads and sums (`bilinear_at`: the same values
    as `_lookup_range`). 1M random lookups: 1.33-1.36x faster than `_lookup_range` on a 1024^2
    texture, 1.5x on 64^2 (paired). The frames' pass keeps `_lookup_range`: through this its
    first compile took 12 s longer for 1.11x on the 1024^2 example bilinear frame."""
    h, w = tex.shape[0], tex.shape[1]
    buf = tex.reshape(-1)
    U = np.empty(BLOCK)
    V = np.empty(BLOCK)
    O = np.empty((2, 4, BLOCK), np.uint64)
    W = np.empty((2, 4, BLOCK))
    n_blocks = (k1 - k0 + BLOCK - 1) // BLOCK
    cur = 0
    _bilinear_block(k0, min(BLOCK, k1 - k0), uv, w, h, nc, mode, U, V, O[0], W[0])
    for b in range(n_blocks):
        s = k0 + b * BLOCK
        n = min(BLOCK, k1 - s)
        nxt = 1 - cur
        n2 = 0
        if b + 1 < n_blocks:
            n2 = min(BLOCK, k1 - s - BLOCK)
            _bilinear_block(s + BLOCK, n2, uv, w, h, nc, mode, U, V, O[nxt], W[nxt])
        Oc, Wc, On = O[cur], W[cur], O[nxt]
        for t in range(np.uint64(n)):
            if t < n2:
                prefetch(buf, On[0, t])
                prefetch(buf, On[2, t])
            p = np.uint64(s) + t
            for ch in range(nc):
                out[p, np.uint64(ch)] = bilinear_at(buf, Oc[0, t], Oc[1, t], Oc[2, t], Oc[3, t], Wc[0, t], Wc[1, t], Wc[2, t], Wc[3, t], ch)
            for ch in range(nc, n_out):
                out[p, np.uint64(ch)] = out[p, 0]
        cur = nxt


@njit(cache=True, inline="always")
def _lookup_range(kind, tex, mode, border, uv, out, idx, k0, k1, by_index, nc, n_out):
    """out[p, ch] = the lookup at uv[p] for every channel of ``out`` (a texture with one channel
    fills them all), p = idx[k] (``by_index``) or k, for k in [k0, k1); over a list of uv (not
    ``by_index``: any order, random lookups among them) the texels PREFETCH_AHEAD lookups ahead are
    asked for first (`aliasing.jit.prefetch`). One loop per filter, the
    pixel's lookup written into it: as a helper inlined per pixel the same lookup ran 2.7x slower
    (7.3 against 2.6 ms for a 1024^2 point frame, paired in one process), and so did writing through
    a view ``out[p]`` per pixel, each view a reference-counted object. Indices are unsigned
    (`aliasing.jit`). ``nc`` and ``n_out`` are the texture's and ``out``'s channel counts, passed
    in so that the frames' loops have them as constants (`shade_pixels`)."""
    h, w = tex.shape[0], tex.shape[1]
    buf = tex.reshape(-1)
    end = np.uint64(k1)
    ahead = np.uint64(PREFETCH_AHEAD)
    if kind == POINT:
        for k in range(np.uint64(k0), end):
            p = np.uint64(idx[k]) if by_index else k
            if not by_index and k + ahead < end:
                _prefetch_lookup(POINT, buf, w, h, nc, uv[k + ahead, 0], uv[k + ahead, 1])
            i, j = point_setup(uv[p, 0], uv[p, 1], w, h, mode)
            for ch in range(nc):
                out[p, np.uint64(ch)] = texel_flat(buf, 0, w, i, j, nc, ch, border)
            for ch in range(nc, n_out):
                out[p, np.uint64(ch)] = out[p, 0]
    else:
        for k in range(np.uint64(k0), end):
            p = np.uint64(idx[k]) if by_index else k
            if not by_index and k + ahead < end:
                _prefetch_lookup(BILINEAR, buf, w, h, nc, uv[k + ahead, 0], uv[k + ahead, 1])
            i0, i1, j0, j1, a, b = bilinear_setup(uv[p, 0], uv[p, 1], w, h, mode)
            if i0 < 0 or i1 < 0 or j0 < 0 or j1 < 0:  # a border texel: read one by one
                for ch in range(nc):
                    out[p, np.uint64(ch)] = bilinear_combine(tex, i0, i1, j0, j1, a, b, ch, border)
            else:  # the same sum, the weights and texel offsets computed once for all channels (through
                # `_mip.level_channel`, which recomputes them per channel, bilinear frames and random
                # lookups measured 6-10% slower, paired)
                w00, w10, w01, w11 = bilinear_weights(a, b)
                o00, o10, o01, o11 = corner_offsets(0, w, nc, i0, i1, j0, j1)
                for ch in range(nc):
                    out[p, np.uint64(ch)] = bilinear_at(buf, o00, o10, o01, o11, w00, w10, w01, w11, ch)
            for ch in range(nc, n_out):
                out[p, np.uint64(ch)] = out[p, 0]


@njit(**KERNEL)
def _points_rows(k0, k1, kind, tex, mode, border, uv, out, fast):
    if fast and kind == BILINEAR:
        _bilinear_blocks(tex, mode, uv, out, k0, k1, tex.shape[2], out.shape[1])
    else:
        _lookup_range(kind, tex, mode, border, uv, out, np.empty(0, np.int64), k0, k1, False, tex.shape[2], out.shape[1])


@njit(parallel=True, **KERNEL)
def _points(kind, tex, mode, border, uv, out, fast):
    """out[k] = the lookup at uv[k]: the public ``sample``, the same inlined lookup as `_pixels`
    without the pixel index array (random lookups were measured 10-15% slower through it)."""
    n = uv.shape[0]
    for c in prange(n_chunks(n)):
        _points_rows(c * CHUNK, min(n, (c + 1) * CHUNK), kind, tex, mode, border, uv, out, fast)


@njit(**KERNEL)
def _pixels_rows(k0, k1, kind, tex, mode, border, uv_image, idx, image):
    # flat (H W, C) views, made once per range: a pixel's row and column would cost an integer
    # division per lookup; a frame's 3 channels as constants (`shade_pixels`)
    _lookup_range(kind, tex, mode, border, uv_image.reshape(-1, 2), image.reshape(-1, 3), idx, k0, k1, True, 3, 3)


@njit(parallel=True, **KERNEL)
def _pixels(kind, tex, mode, border, uv_image, idx, image):
    n = idx.shape[0]
    for c in prange(n_chunks(n)):
        _pixels_rows(c * CHUNK, min(n, (c + 1) * CHUNK), kind, tex, mode, border, uv_image, idx, image)


def sample(kind: int, texture, uv, jacobian=None) -> np.ndarray:
    """Colours (N, C) float64 of ``texture`` at uv (N, 2) by the footprint-free filter ``kind``:
    the renderer's lookup (`_lookup_range`, inlined in both loops)."""
    uv, _ = check_inputs(texture, uv, jacobian, footprint=False)
    n = len(uv)
    out = np.empty((n, texture.channels))
    _points(kind, texture.linear, texture.wrap_code, texture.border_linear, uv, out, fast_wrap(texture, texture.width, texture.height))
    return out


def shade_pixels(kind: int, texture, uv_image, idx, image):
    """``image[pixel] = lookup(uv[pixel])`` for flat pixel indices ``idx`` of an (H, W, 3) image,
    from the texture's `frame_texels` (grey repeated, alpha dropped): the loops run with 3
    channels as a constant. With the channel counts as variables each channel loop kept its trip
    count and index arithmetic at run time: this pass took 1.59x (point) and 1.31x (bilinear)
    longer on the 1024^2 example frame (paired, the 2-core machine). The lookups' loops (`sample`)
    keep them as variables: both loops in one kernel doubled its first compile (28 -> 57 s)."""
    if image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"the footprint-free filters shade (H, W, 3) images, got shape {image.shape}")
    tex, border = texture.frame_texels()
    _pixels(kind, tex, texture.wrap_code, border, uv_image, idx, image)
