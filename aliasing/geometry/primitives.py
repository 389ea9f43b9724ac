"""Primitives: a textured plane, a subdivided grid, and the study's `checker_plane`."""

from __future__ import annotations

import math

import numpy as np

from aliasing.camera import Camera
from aliasing.errors import GeometryError
from aliasing.limits import MAX_SUBDIVISIONS
from aliasing.geometry.mesh import Mesh

__all__ = ["grid", "plane", "checker_plane", "checker_plane_frame"]


def _positive(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.number)) or not math.isfinite(value):
        raise GeometryError(f"{name} must be a finite number, got {value!r}")
    if value <= 0:
        raise GeometryError(f"{name} must be > 0, got {value}")
    return float(value)


def grid(n: int = 1, width: float = 1.0, height: float = 1.0, uv0=(0.0, 0.0), uv1=(1.0, 1.0)) -> Mesh:
    """An n x n grid of quads (2 n^2 triangles) in the local plane z = 0, centred at the origin.

    Vertex (s, t, 0) with s in [-width/2, width/2] and t in [-height/2, height/2] gets
    u = uv0[0] + (s / width + 1/2) (uv1[0] - uv0[0]) and likewise v along t: texture coordinates are
    affine in position, so the grid is a plane textured exactly like `plane`, only tessellated.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise GeometryError(f"grid subdivisions must be a whole number >= 1, got {n!r}")
    if n > MAX_SUBDIVISIONS:
        raise GeometryError(f"grid subdivisions must be <= {MAX_SUBDIVISIONS} ({2 * MAX_SUBDIVISIONS ** 2 / 1e6:.0f}M triangles), got {n}")
    width = _positive("grid width", width)
    height = _positive("grid height", height)
    k = np.arange(n + 1, dtype=np.float64) / n  # 0 .. 1
    fs, ft = np.meshgrid(k, k, indexing="xy")  # fs along columns (s), ft along rows (t)
    s = (fs - 0.5) * width
    t = (ft - 0.5) * height
    pos = np.stack([s.ravel(), t.ravel(), np.zeros(s.size)], axis=1)
    u = uv0[0] + fs.ravel() * (uv1[0] - uv0[0])
    v = uv0[1] + ft.ravel() * (uv1[1] - uv0[1])
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="xy")
    a = (j * (n + 1) + i).ravel()
    b, c, d = a + 1, a + n + 1, a + n + 2
    tris = np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)])
    return Mesh(pos, np.stack([u, v], axis=1), tris)


def plane(width: float = 1.0, height: float = 1.0, uv0=(0.0, 0.0), uv1=(1.0, 1.0)) -> Mesh:
    """A textured rectangle of two triangles (a 1 x 1 `grid`)."""
    return grid(1, width, height, uv0, uv1)


def checker_plane_frame(camera: Camera, *, distance: float, obliquity: float):
    """Centre C and in-plane axes (e_s, e_t) and normal of the study plane (see `checker_plane`)."""
    theta = math.radians(obliquity)
    f, up, right = camera.forward, camera.true_up, camera.right
    centre = np.asarray(camera.position) + distance * f
    tilted_up = math.cos(theta) * up + math.sin(theta) * f
    normal = -math.cos(theta) * f + math.sin(theta) * up
    return centre, right, -tilted_up, normal


def checker_plane(
    camera: Camera,
    *,
    size: float = 1.0,
    repeats: float = 1.0,
    distance: float = 2.0,
    obliquity: float = 0.0,
    rotation: float = 0.0,
    subdivisions: int = 1,
) -> Mesh:
    """A square textured plane placed in front of ``camera``: the scene every study sweeps.

    Parameters
    ----------
    size : float
        Side length in world units.
    repeats : float
        How many times the texture repeats across the side: (u, v) span [0, repeats].
    distance : float
        Distance from the eye to the plane's centre, which lies on the view axis.
    obliquity : float
        Angle in degrees, in [0, 90], between the plane's normal and the direction back to the eye;
        0 faces the camera, 90 is edge-on. The tilt is about the camera's x axis, the top edge moving
        away, so that the plane recedes towards the top of the image like a floor.
    rotation : float
        In-plane rotation of the texture, degrees, about the plane's centre (the outline stays).
    subdivisions : int
        Quads per side (n x n grid); 1 gives two triangles.

    Notes
    -----
    With camera axes right r, up y and forward f, and theta = obliquity:
    C = eye + distance f, e_s = r, e_t = -(cos theta y + sin theta f), normal
    N = -cos theta f + sin theta y (so N . (-f) = cos theta). A point C + s e_s + t e_t with
    s, t in [-size/2, size/2] has (u, v) = repeats / size * R(rotation) (s, t) + repeats / 2. At
    obliquity 0 and rotation 0, u grows to the right and v downwards, so the texture's row 0 is the
    top of the image as in docs/texture-mapping.md.
    """
    size = _positive("checker_plane.size", size)
    repeats = _positive("checker_plane.repeats", repeats)
    distance = _positive("checker_plane.distance", distance)
    for name, val in (("obliquity", obliquity), ("rotation", rotation)):
        if isinstance(val, bool) or not isinstance(val, (int, float, np.number)) or not math.isfinite(val):
            raise GeometryError(f"checker_plane.{name} must be a finite number of degrees, got {val!r}")
    if not 0.0 <= obliquity <= 90.0:
        raise GeometryError(f"checker_plane.obliquity must be in [0, 90] degrees, got {obliquity}")
    local = grid(subdivisions, size, size)
    s, t = local.positions[:, 0], local.positions[:, 1]
    phi = math.radians(rotation)
    k = repeats / size
    u = k * (math.cos(phi) * s - math.sin(phi) * t) + repeats / 2.0
    v = k * (math.sin(phi) * s + math.cos(phi) * t) + repeats / 2.0
    centre, e_s, e_t, _ = checker_plane_frame(camera, distance=distance, obliquity=obliquity)
    pos = centre + s[:, None] * e_s + t[:, None] * e_t
    return Mesh(pos, np.stack([u, v], axis=1), local.triangles)
