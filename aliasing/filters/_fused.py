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

from aliasing.filters._common import bilinear_combine, bilinear_setup, check_inputs, point_setup, texel
from aliasing.jit import CHUNK, n_chunks

__all__ = ["POINT", "BILINEAR", "sample", "shade_pixels"]

POINT, BILINEAR = 0, 1


@njit(cache=True, inline="always")
def _lookup_into(kind, tex, u, v, mode, border, out, p):
    """out[p, ch] = the lookup at (u, v) for every channel of ``out`` (a texture with one channel
    fills them all). Written element by element, not through a view ``out[p]`` per pixel (each
    view is a reference-counted object: in a micro-benchmark on the loaded 2-core machine the
    views took up to half the time of random lookups; unloaded the two were within noise)."""
    nc = tex.shape[2]
    if kind == POINT:
        i, j = point_setup(u, v, tex.shape[1], tex.shape[0], mode)
        for ch in range(nc):
            out[p, ch] = texel(tex, i, j, ch, border)
    else:
        i0, i1, j0, j1, a, b = bilinear_setup(u, v, tex.shape[1], tex.shape[0], mode)
        for ch in range(nc):
            out[p, ch] = bilinear_combine(tex, i0, i1, j0, j1, a, b, ch, border)
    for ch in range(nc, out.shape[1]):
        out[p, ch] = out[p, 0]


@njit(cache=True)
def _points_rows(k0, k1, kind, tex, mode, border, uv, out):
    for k in range(k0, k1):
        _lookup_into(kind, tex, uv[k, 0], uv[k, 1], mode, border, out, k)


@njit(cache=True, parallel=True)
def _points(kind, tex, mode, border, uv, out):
    """out[k] = the lookup at uv[k]: the public ``sample``, the same inlined lookup as `_pixels`
    without the pixel index array (random lookups were measured 10-15% slower through it)."""
    n = uv.shape[0]
    for c in prange(n_chunks(n)):
        _points_rows(c * CHUNK, min(n, (c + 1) * CHUNK), kind, tex, mode, border, uv, out)


@njit(cache=True)
def _pixels_rows(k0, k1, kind, tex, mode, border, uv_image, idx, image):
    # flat (H W, C) views, made once per range: a pixel's row and column would cost an integer
    # division per lookup
    uv = uv_image.reshape(-1, 2)
    out = image.reshape(-1, image.shape[2])
    for k in range(k0, k1):
        p = idx[k]
        _lookup_into(kind, tex, uv[p, 0], uv[p, 1], mode, border, out, p)


@njit(cache=True, parallel=True)
def _pixels(kind, tex, mode, border, uv_image, idx, image):
    n = idx.shape[0]
    for c in prange(n_chunks(n)):
        _pixels_rows(c * CHUNK, min(n, (c + 1) * CHUNK), kind, tex, mode, border, uv_image, idx, image)


def sample(kind: int, texture, uv, jacobian=None) -> np.ndarray:
    """Colours (N, C) float64 of ``texture`` at uv (N, 2) by the footprint-free filter ``kind``:
    the renderer's lookup (`_lookup_into`, inlined in both loops)."""
    uv, _ = check_inputs(texture, uv, jacobian, footprint=False)
    n = len(uv)
    out = np.empty((n, texture.channels))
    _points(kind, texture.linear, texture.wrap_code, texture.border_linear, uv, out)
    return out


def shade_pixels(kind: int, texture, uv_image, idx, image):
    """``image[pixel] = lookup(uv[pixel])`` for flat pixel indices ``idx``; a texture's alpha
    channel is not written into the 3-channel image."""
    tex = np.ascontiguousarray(texture.linear[:, :, : image.shape[2]])
    _pixels(kind, tex, texture.wrap_code, texture.border_linear, uv_image, idx, image)
