"""How the compiled kernels split a frame's pixels over threads (numba ``prange``)."""

from __future__ import annotations

from numba import njit

__all__ = ["CHUNK", "n_chunks"]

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
