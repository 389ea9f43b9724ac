"""Shared pieces of the filter kernels: input checks and the one texel fetch with wrapping."""

from __future__ import annotations

import numpy as np
from numba import njit

from aliasing.errors import FilterError
from aliasing.texture.wrap import wrap_index

__all__ = ["check_inputs", "fetch", "texel"]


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
def fetch(tex, i, j, ch, mode, border):
    """Texel (column i, row j, channel ch) after wrapping both indices; the border colour where
    the wrap mode says so."""
    h, w = tex.shape[0], tex.shape[1]
    ii = wrap_index(i, w, mode)
    jj = wrap_index(j, h, mode)
    if ii < 0 or jj < 0:
        return border[ch]
    return np.float64(tex[jj, ii, ch])


@njit(cache=True, inline="always")
def texel(tex, ii, jj, ch, border):
    """Texel at already-wrapped indices (column ii, row jj); -1 in either means the border colour."""
    if ii < 0 or jj < 0:
        return border[ch]
    return np.float64(tex[jj, ii, ch])
