"""Shared pieces of the filter kernels: input checks, the texel read, and the compiled loops."""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from aliasing.errors import FilterError

__all__ = ["check_inputs", "texel", "make_point_kernels", "PointFilter"]


def check_inputs(texture, uv, jacobian):
    """Validate and convert the arguments of a filter's ``sample``: uv (N, 2), J (N, 2, 2)."""
    uv = np.asarray(uv, dtype=np.float64)
    if uv.ndim != 2 or uv.shape[1] != 2:
        raise FilterError(f"uv must have shape (N, 2), got {uv.shape}")
    if jacobian is None:
        jacobian = np.zeros((len(uv), 2, 2))
    jacobian = np.asarray(jacobian, dtype=np.float64)
    if jacobian.shape != (len(uv), 2, 2):
        raise FilterError(f"jacobian must have shape (N, 2, 2) = ({len(uv)}, 2, 2) texels per pixel, got {jacobian.shape}")
    if not np.all(np.isfinite(uv)):
        raise FilterError("uv holds NaN or inf; texture coordinates must be finite")
    if not np.all(np.isfinite(jacobian)):
        raise FilterError("jacobian holds NaN or inf; footprints must be finite")
    return np.ascontiguousarray(uv), np.ascontiguousarray(jacobian)


@njit(cache=True, inline="always")
def texel(tex, ii, jj, ch, border):
    """Texel at already-wrapped indices (column ii, row jj); -1 in either means the border colour."""
    if ii < 0 or jj < 0:
        return border[ch]
    return np.float64(tex[jj, ii, ch])


def make_point_kernels(lookup):
    """Compiled loops around a footprint-free per-point ``lookup(tex, u, v, mode, border, out)``.

    Returns ``(points, pixels)``: ``points(tex, uv, mode, border, out)`` fills out (N, C) for uv
    (N, 2) (the public ``sample``), and ``pixels(tex, mode, border, uv_image, idx, image)`` shades
    the flat pixel indices ``idx`` of an (H, W, 3) image straight from the (H, W, 2) uv buffer, with
    no intermediate (N, C) arrays (the renderer's fused path: a 1024^2 frame spent 20 ms allocating
    and copying them). The lookup is closed over, so numba inlines it (passing it as an argument
    was measured 2x slower).
    """

    @njit(cache=True, parallel=True)
    def points(tex, uv, mode, border, out):
        for k in prange(uv.shape[0]):
            lookup(tex, uv[k, 0], uv[k, 1], mode, border, out[k])

    @njit(cache=True, parallel=True)
    def pixels(tex, mode, border, uv_image, idx, image):
        width = image.shape[1]
        nc = tex.shape[2]
        for k in prange(idx.shape[0]):
            p = idx[k]
            r = p // width
            c = p - r * width
            px = image[r, c]
            lookup(tex, uv_image[r, c, 0], uv_image[r, c, 1], mode, border, px)
            for ch in range(nc, px.shape[0]):
                px[ch] = px[0]  # grey textures fill every channel

    return points, pixels


class PointFilter:
    """A footprint-free filter: ``sample`` (the public signature) and the renderer's fused shading."""

    def __init__(self, lookup):
        self._points, self._pixels = make_point_kernels(lookup)

    def sample(self, texture, uv, jacobian=None, *, options=None) -> np.ndarray:
        uv, _ = check_inputs(texture, uv, jacobian)
        out = np.empty((len(uv), texture.channels))
        self._points(texture.linear, uv, texture.wrap_code, texture.border_linear, out)
        return out

    def shade_pixels(self, texture, uv_image, idx, image):
        """``image[pixel] = lookup(uv[pixel])`` for flat pixel indices ``idx``; a texture's alpha
        channel is not written into the 3-channel image."""
        tex = np.ascontiguousarray(texture.linear[:, :, : image.shape[2]])
        self._pixels(tex, texture.wrap_code, texture.border_linear, uv_image, idx, image)
