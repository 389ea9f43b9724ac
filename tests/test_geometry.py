import math

import numpy as np
import pytest

from aliasing.camera import Camera
from aliasing.errors import GeometryError
from aliasing.geometry import Mesh, checker_plane, grid, plane


def test_grid_and_plane_counts_and_affine_uv():
    g = grid(5, 2.0, 3.0, (0, 0), (4, 6))
    assert g.n_triangles == 50 and len(g.positions) == 36
    # uv is affine in position: u = (s / width + 1/2) * 4
    np.testing.assert_allclose(g.uv[:, 0], (g.positions[:, 0] / 2 + 0.5) * 4, atol=1e-15)
    np.testing.assert_allclose(g.uv[:, 1], (g.positions[:, 1] / 3 + 0.5) * 6, atol=1e-15)
    assert plane().n_triangles == 2


@pytest.mark.parametrize("obliquity", [0.0, 30.0, 75.0, 89.0])
@pytest.mark.parametrize("rotation", [0.0, 20.0])
def test_checker_plane_parameters_are_exact(obliquity, rotation):
    cam = Camera(position=(1, 2, 3), target=(4, 2, 7), up=(0, 1, 0))
    m = checker_plane(cam, size=6.0, repeats=3.0, distance=5.0, obliquity=obliquity, rotation=rotation, subdivisions=3)
    p = cam.to_camera(m.positions)
    centre = p.mean(axis=0)  # the grid is symmetric about its centre
    np.testing.assert_allclose(centre, [0, 0, 5.0], atol=1e-12)
    n = np.cross(p[1] - p[0], p[4] - p[0])
    n /= np.linalg.norm(n)
    angle = math.degrees(math.acos(abs(n @ np.array([0, 0, -1.0]))))
    assert angle == pytest.approx(obliquity, abs=1e-9)
    # the tilt is about the camera x axis: the plane's right edge direction is the camera x axis
    np.testing.assert_allclose(abs(((p[1] - p[0]) / np.linalg.norm(p[1] - p[0])) @ [1, 0, 0]), 1.0, atol=1e-12)
    # side length and texture repeats: uv changes by `repeats` along a side
    corners = p[[0, 3, 12, 15]]
    assert np.linalg.norm(corners[1] - corners[0]) == pytest.approx(6.0)
    du = m.uv[3] - m.uv[0]
    assert np.linalg.norm(du) == pytest.approx(3.0)
    assert math.degrees(math.atan2(du[1], du[0])) == pytest.approx(rotation, abs=1e-9)
    np.testing.assert_allclose(m.uv.mean(axis=0), [1.5, 1.5], atol=1e-12)
    if rotation == 0:
        # v = 0 (texture row 0) is the far, upper edge: z = d + (size/2) sin(theta); v = repeats the near one
        s = math.sin(math.radians(obliquity))
        np.testing.assert_allclose(p[m.uv[:, 1] == m.uv[:, 1].min(), 2], 5 + 3 * s, atol=1e-12)
        np.testing.assert_allclose(p[m.uv[:, 1] == m.uv[:, 1].max(), 2], 5 - 3 * s, atol=1e-12)

def test_mesh_rejects_bad_arrays():
    with pytest.raises(GeometryError, match="positions"):
        Mesh(np.zeros((3, 2)), np.zeros((3, 2)), [[0, 1, 2]])
    with pytest.raises(GeometryError, match=r"positions\[1\]"):
        Mesh([[0, 0, 0], [np.nan, 0, 0], [0, 1, 0]], np.zeros((3, 2)), [[0, 1, 2]])
    with pytest.raises(GeometryError, match=r"uv\[2\]"):
        Mesh(np.zeros((3, 3)), [[0, 0], [0, 0], [np.inf, 0]], [[0, 1, 2]])
    with pytest.raises(GeometryError, match="triangles index"):
        Mesh(np.zeros((3, 3)), np.zeros((3, 2)), [[0, 1, 3]])
    with pytest.raises(GeometryError, match="one \\(u, v\\) per vertex"):
        Mesh(np.zeros((3, 3)), np.zeros((2, 2)), [[0, 1, 2]])


@pytest.mark.parametrize("kw, field", [({"obliquity": 91}, "obliquity"), ({"distance": 0}, "distance"), ({"size": -1}, "size"),
                                       ({"repeats": float("nan")}, "repeats"), ({"subdivisions": 0}, "subdivisions")])
def test_checker_plane_rejects_out_of_range(kw, field):
    with pytest.raises(GeometryError, match=field):
        checker_plane(Camera(), **kw)
