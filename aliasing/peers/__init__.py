"""Peers: other implementations drawing the same scenes, as methods named ``PREFIX:MODE``
(`aliasing.methods`): ``gl:`` OpenGL through moderngl on Mesa llvmpipe (`aliasing.peers.gl`),
``oiio:`` OpenImageIO's TextureSystem (`aliasing.peers.oiio`), ``mitsuba:`` Mitsuba 3
(`aliasing.peers.mitsuba`). Each module imports its renderer on first use, so the package does
not depend on them (``pip install -e '.[peers]'``).
"""

from __future__ import annotations

import time

from aliasing.peers import gl, mitsuba, oiio
from aliasing.peers.gl import GLRenderer

__all__ = ["FAMILIES", "GLRenderer", "best_of", "best_interleaved"]

#: prefix -> family, in the order method names are listed
FAMILIES = {f.prefix: f for f in (gl.FAMILY, oiio.FAMILY, mitsuba.FAMILY)}


def best_of(fn, repeats: int = 5) -> float:
    """Best wall time of ``repeats`` calls after one warm-up call, in seconds."""
    fn()
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def best_interleaved(fns: dict, rounds: int = 5, repeats: int = 3) -> dict:
    """{name: best wall time} of each function, measured in ``rounds`` interleaved rounds of
    `best_of` ``repeats``: on a shared machine slow phases last seconds, and timing one side
    after the other put them on one side only (the same code was measured 25% apart that way)."""
    best = {k: float("inf") for k in fns}
    for _ in range(rounds):
        for k, fn in fns.items():
            best[k] = min(best[k], best_of(fn, repeats))
    return best
