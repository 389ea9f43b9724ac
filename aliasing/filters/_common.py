"""Shared pieces of the filter kernels: input checks, the texel read, and the compiled loops."""

from __future__ import annotations

import numpy as np
from numba import njit

from aliasing.errors import FilterError

__all__ = ["check_inputs", "texel", "CHUNK", "n_chunks"]

#: Pixels per task of the parallel drivers. Each heavy kernel is a serial loop over a range of
#: pixels (``_*_rows``, its helpers inlined there) and a parallel driver over ranges of CHUNK:
#: numba's parfor passes on a large inlined loop body are what made the first run slow (EWA's
#: kernel alone took 87 s to compile with the body in the parallel loop, 5 s now), while inlining
#: into a serial loop keeps the hot path as fast as before (benchmarks/bench_first_run.py).
CHUNK = 1024


@njit(cache=True)
def n_chunks(n: int) -> int:
    """How many CHUNK-sized ranges cover n pixels (the parallel drivers' trip count)."""
    return (n + CHUNK - 1) // CHUNK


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
