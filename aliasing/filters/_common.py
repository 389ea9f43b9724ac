"""Shared pieces of the filter kernels: input checks, the texel read, and the compiled loops."""

from __future__ import annotations

import numpy as np
from numba import njit

from aliasing.errors import FilterError

__all__ = ["check_inputs", "texel"]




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
