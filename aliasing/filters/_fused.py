"""The compiled loops of the footprint-free filters (point, bilinear), one pair serving both.

``points`` fills colours (N, C) for uv (N, 2): the public ``sample``. ``pixels`` shades the flat
pixel indices of an (H, W, 3) image straight from the (H, W, 2) uv buffer, with no intermediate
(N, C) arrays (a 1024^2 frame spent 20 ms allocating and copying them): the renderer's fused pass.
The filter is chosen by an integer switch rather than by passing the lookup function (measured 2x
slower) or closing over it (numba then recompiled the loops in every process, 1.4-3 s a command).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from aliasing.filters._common import bilinear_lookup, check_inputs, point_lookup

__all__ = ["POINT", "BILINEAR", "sample", "shade_pixels"]

POINT, BILINEAR = 0, 1


@njit(cache=True, inline="always")
def _lookup(kind, tex, u, v, mode, border, out):
    if kind == POINT:
        point_lookup(tex, u, v, mode, border, out)
    else:
        bilinear_lookup(tex, u, v, mode, border, out)


@njit(cache=True, parallel=True)
def _points(kind, tex, uv, mode, border, out):
    for k in prange(uv.shape[0]):
        _lookup(kind, tex, uv[k, 0], uv[k, 1], mode, border, out[k])


@njit(cache=True, parallel=True)
def _pixels(kind, tex, mode, border, uv_image, idx, image):
    width = image.shape[1]
    nc = tex.shape[2]
    for k in prange(idx.shape[0]):
        r = idx[k] // width
        c = idx[k] - r * width
        px = image[r, c]
        _lookup(kind, tex, uv_image[r, c, 0], uv_image[r, c, 1], mode, border, px)
        for ch in range(nc, px.shape[0]):
            px[ch] = px[0]  # grey textures fill every channel


def sample(kind: int, texture, uv, jacobian=None) -> np.ndarray:
    """Colours (N, C) float64 of ``texture`` at uv (N, 2) by the footprint-free filter ``kind``."""
    uv, _ = check_inputs(texture, uv, jacobian)
    out = np.empty((len(uv), texture.channels))
    _points(kind, texture.linear, uv, texture.wrap_code, texture.border_linear, out)
    return out


def shade_pixels(kind: int, texture, uv_image, idx, image):
    """``image[pixel] = lookup(uv[pixel])`` for flat pixel indices ``idx``; a texture's alpha
    channel is not written into the 3-channel image."""
    tex = np.ascontiguousarray(texture.linear[:, :, : image.shape[2]])
    _pixels(kind, tex, texture.wrap_code, texture.border_linear, uv_image, idx, image)
