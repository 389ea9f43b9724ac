"""2 x 2 quad finite differences of (u, v), as GPUs compute dFdx/dFdy (coarse derivatives).

GPUs shade pixels in 2 x 2 quads and take derivatives as differences between the quad's pixels:
du/dx = u(x0 + 1, y0) - u(x0, y0), du/dy = u(x0, y0 + 1) - u(x0, y0) at the quad's top-left pixel
(x0, y0) = (2 floor(c/2), 2 floor(r/2)), the same for all four pixels ("coarse" derivatives, the
choice OpenGL 4.6 section 8.13.1 permits and most hardware makes). Pixels of the quad outside the
triangle are "helper" invocations that still evaluate the triangle's interpolants; here they are
the triangle's exact projective map (`aliasing.raster.projective`) at those pixel centres.

References
----------
.. [1] OpenGL 4.6 core specification, section 8.13.1 "Derivative Functions" (dFdxCoarse).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from aliasing.footprint import apply_map, texel_jacobian

__all__ = ["quad_jacobian"]


@njit(cache=True, parallel=True)
def _quad(maps, tri, width, idx, tw, th, out):
    for k in prange(idx.shape[0]):
        p = idx[k]
        r = p // width
        c = p - r * width
        m = maps[tri[r, c]]
        x0 = (c - (c % 2)) + 0.5
        y0 = (r - (r % 2)) + 0.5
        u00, v00, _ = apply_map(m, x0, y0)
        u10, v10, _ = apply_map(m, x0 + 1.0, y0)
        u01, v01, _ = apply_map(m, x0, y0 + 1.0)
        out[k, 0, 0], out[k, 0, 1], out[k, 1, 0], out[k, 1, 1] = texel_jacobian(u10 - u00, u01 - u00, v10 - v00, v01 - v00, tw, th)


def quad_jacobian(maps: np.ndarray, global_triangle: np.ndarray, idx: np.ndarray, width: int, height: int) -> np.ndarray:
    """J (N, 2, 2) in texels per pixel by coarse quad differences for flat pixel indices ``idx``.

    ``maps`` are the projective maps of all source triangles, ``global_triangle`` (H, W) the index
    into them per pixel, ``width``/``height`` the texture's size. A helper pixel whose ray misses
    the plane (beyond the horizon) gives an infinite difference; it is replaced by 0 so the
    footprint degrades to the base level rather than producing NaN.
    """
    out = np.empty((len(idx), 2, 2))
    _quad(maps, global_triangle, global_triangle.shape[1], idx, float(width), float(height), out)
    out[~np.isfinite(out)] = 0.0
    return out
