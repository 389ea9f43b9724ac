"""A pixel's footprint in texture space: the maths every stage shares, written once.

A pixel's footprint is the image of its square under the projective map from the screen to
(u, v); to first order the parallelogram uv + J [-1/2, 1/2]^2 with the Jacobian
J = [[du/dx, du/dy], [dv/dx, dv/dy]] (texels per pixel). The filters choose levels from J's
column lengths, singular values or bounding box, the reference integrates the projective map
itself, and the views draw all of them; each quantity is defined here and nowhere else:

- `apply_map`: (u, v) = (M (x, y, 1))[:2] / (M (x, y, 1))[2], the perspective-correct map of one
  triangle (the perspective-correct barycentric formula in matrix form);
- `texel_jacobian`: J in texels per pixel from the uv Jacobian (the u row times W, the v row times H);
- `sigma_max`, `singular_values`: J's singular values, cancellation-free (the eigenvalue form
  sqrt((a + sqrt(a^2 - 4 det^2)) / 2) loses digits near equal singular values);
- `box_extents`: the sides of the footprint's axis-aligned bounding box, |du/dx| + |du/dy| and
  |dv/dx| + |dv/dy| (RIP's per-axis scales, SAT's rectangle);
- `global_triangles`: each covered pixel's triangle as an index into the concatenated triangles of
  all objects (`aliasing.raster.projective.projective_maps`' order);
- `FootprintShape`: what one filter makes of one pixel's footprint, in base-level texels, as the
  3D views draw it (a filter's descriptor returns it from ``view``; the views know no filter).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit, prange

__all__ = ["FootprintShape", "CURVE_STYLES", "POINT_STYLES", "UNIT_SQUARE", "apply_map", "texel_jacobian", "sigma_max", "singular_values", "singular_values_of", "box_extents", "global_triangles"]


@njit(cache=True, inline="always")
def apply_map(m, x, y):
    """(u, v) = (M (x, y, 1))[:2] / (M (x, y, 1))[2] for one 3 x 3 map, and the denominator W."""
    uu = m[0, 0] * x + m[0, 1] * y + m[0, 2]
    vv = m[1, 0] * x + m[1, 1] * y + m[1, 2]
    ww = m[2, 0] * x + m[2, 1] * y + m[2, 2]
    return uu / ww, vv / ww, ww


@njit(cache=True, inline="always")
def texel_jacobian(du_dx, du_dy, dv_dx, dv_dy, w, h):
    """J in texels per pixel from the uv Jacobian (uv units per pixel) of a w x h texture: the u
    row times w, the v row times h. Returns (j00, j01, j10, j11)."""
    return du_dx * w, du_dy * w, dv_dx * h, dv_dy * h


@njit(cache=True, inline="always")
def sigma_max(j00, j01, j10, j11):
    """The larger singular value of [[j00, j01], [j10, j11]] as a sum of two non-negative terms,
    (|(a + d, b - c)| + |(a - d, b + c)|) / 2, after scaling by the largest entry (no overflow)."""
    s = max(max(abs(j00), abs(j01)), max(abs(j10), abs(j11)))
    if s == 0.0:
        return 0.0
    a00, a01, a10, a11 = j00 / s, j01 / s, j10 / s, j11 / s
    return s * 0.5 * (math.hypot(a00 + a11, a01 - a10) + math.hypot(a00 - a11, a01 + a10))


@njit(cache=True, inline="always")
def singular_values(j00, j01, j10, j11):
    """(sigma_max, sigma_min) of J; sigma_min = |det J| / sigma_max (0 for a singular J)."""
    smax = sigma_max(j00, j01, j10, j11)
    if smax == 0.0 or not math.isfinite(smax):
        return smax, 0.0
    s = max(max(abs(j00), abs(j01)), max(abs(j10), abs(j11)))
    det = (j00 / s) * (j11 / s) - (j01 / s) * (j10 / s)
    return smax, min(abs(det) * s * (s / smax), smax)


@njit(cache=True, parallel=True)
def _singular_values_kernel(jac, out):
    for k in prange(jac.shape[0]):
        out[k, 0], out[k, 1] = singular_values(jac[k, 0, 0], jac[k, 0, 1], jac[k, 1, 0], jac[k, 1, 1])


def singular_values_of(jacobian) -> np.ndarray:
    """(N, 2) singular values (max, min) of Jacobians (N, 2, 2)."""
    jac = np.ascontiguousarray(jacobian, dtype=np.float64).reshape(-1, 2, 2)
    out = np.empty((len(jac), 2))
    _singular_values_kernel(jac, out)
    return out


@njit(cache=True, inline="always")
def box_extents(j00, j01, j10, j11):
    """Sides (along u, along v) of the bounding box of the parallelogram J [-1/2, 1/2]^2."""
    return abs(j00) + abs(j01), abs(j10) + abs(j11)


def global_triangles(mask, object_id, triangle_id, offsets) -> np.ndarray:
    """(H, W) index of each covered pixel's triangle among all objects' triangles (``offsets``:
    each object's first, `aliasing.raster.projective.object_offsets`); 0 where uncovered."""
    return np.where(mask, np.asarray(offsets)[np.maximum(object_id, 0)] + triangle_id, 0)


#: The corners of the unit square centred on the origin, counter-clockwise from (-1/2, -1/2).
UNIT_SQUARE = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]])
#: How a `FootprintShape` curve is drawn: ``region`` the area the filter averages (a level's
#: square, a RIP rectangle), ``probe`` one of several sub-lookups, ``ellipse`` / ``ellipse_next``
#: a weighting ellipse at the first / the second level it reads.
CURVE_STYLES = ("region", "probe", "ellipse", "ellipse_next")
#: How its points are drawn: ``probe`` positions of lookups, ``weighted`` texels coloured by weight.
POINT_STYLES = ("probe", "weighted")


@dataclass(frozen=True, eq=False)
class FootprintShape:
    """One filter's approximation of one pixel's footprint, in base-level texel coordinates
    (u W, v H), for drawing: closed ``curves`` ((K, 2) points, a style of `CURVE_STYLES`),
    ``points`` (M, 2) drawn by ``point_style`` (with ``weights`` (M,) for ``weighted``), the
    texel grid to draw beneath (``grid``: the finest (level_u, level_v) worth showing, of the
    ``pyramid`` "mip" or "rip"), a ``title`` and a ``caption`` with its numbers, and ``values``:
    those numbers by name (levels, counts) for text output and tests."""

    title: str
    caption: str
    curves: tuple = ()
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    point_style: str = "probe"
    weights: np.ndarray | None = None
    extent_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    grid: tuple = (0, 0)
    pyramid: str = "mip"
    values: dict = field(default_factory=dict)

    def __post_init__(self):
        for _, style in self.curves:
            if style not in CURVE_STYLES:
                raise ValueError(f"FootprintShape curve style must be one of {CURVE_STYLES}, got {style!r}")
        if self.point_style not in POINT_STYLES:
            raise ValueError(f"FootprintShape point_style must be one of {POINT_STYLES}, got {self.point_style!r}")
        if self.pyramid not in ("mip", "rip"):
            raise ValueError(f"FootprintShape pyramid must be 'mip' or 'rip', got {self.pyramid!r}")

    def bounds_points(self) -> np.ndarray:
        """Every point the panel must keep in view: the curves', the points and ``extent_points``."""
        return np.vstack([np.zeros((0, 2))] + [np.asarray(c, float) for c, _ in self.curves]
                         + [np.asarray(self.points, float).reshape(-1, 2), np.asarray(self.extent_points, float).reshape(-1, 2)])
