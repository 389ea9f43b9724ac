import math

import numpy as np
import pytest

from aliasing.camera import Camera, depth_from_z
from aliasing.errors import CameraError


def test_projection_is_the_notes_formula_and_design_pixel_convention():
    cam = Camera(position=(1, 2, 3), target=(1, 2, 10), up=(0, 1, 0), fov_y=50, width=320, height=200)
    h = 100 / math.tan(math.radians(25))
    assert cam.focal_px == pytest.approx(h, rel=1e-15)
    p = np.array([[0.3, -0.2, 2.0], [-1.0, 0.5, 7.0]])
    got = cam.project(p)
    # x' = h x / z, y' = h y / z; column c = W/2 + x', row r = H/2 - y'
    want = np.stack([160 + h * p[:, 0] / p[:, 2], 100 - h * p[:, 1] / p[:, 2]], 1)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_look_at_frame_is_orthonormal_right_handed_as_designed():
    cam = Camera(position=(1, 1, 1), target=(-2, 0.5, 4), up=(0, 1, 0.2))
    b = np.stack([cam.right, cam.true_up, cam.forward])
    np.testing.assert_allclose(b @ b.T, np.eye(3), atol=1e-15)
    np.testing.assert_allclose(cam.forward, (np.array([-3, -0.5, 3])) / np.linalg.norm([-3, -0.5, 3]), atol=1e-15)
    # the target is straight ahead: camera coordinates (0, 0, distance)
    t = cam.to_camera([cam.target])[0]
    np.testing.assert_allclose(t[:2], 0, atol=1e-14)
    assert t[2] == pytest.approx(np.linalg.norm([-3, -0.5, 3]))
    # up maps to +y (top of the image): a point above the target has a smaller row
    above = cam.project(cam.to_camera([np.array(cam.target) + [0, 0.1, 0]]))[0]
    assert above[1] < cam.height / 2
    np.testing.assert_allclose(cam.to_world(cam.to_camera([[3, 4, 5]])), [[3, 4, 5]], atol=1e-14)


def test_depth_is_n_at_near_f_at_far_and_monotone():
    n, f = 0.1, 50.0
    assert depth_from_z(n, n, f) == pytest.approx(n)
    assert depth_from_z(f, n, f) == pytest.approx(f)
    z = np.geomspace(n, f, 1000)
    assert np.all(np.diff(depth_from_z(z, n, f)) > 0)


def test_orthographic_projection():
    cam = Camera(projection="orthographic", ortho_height=4.0, width=100, height=80)
    got = cam.project([[1.0, 1.0, 3.0], [1.0, 1.0, 30.0]])
    np.testing.assert_allclose(got, [[50 + 20, 40 - 20]] * 2)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"fov_y": 0}, "fov_y"), ({"fov_y": 180}, "fov_y"), ({"near": 0}, "near"), ({"near": -1}, "near"),
        ({"near": 1.0, "far": 1.0}, "far"), ({"width": 0}, "width"), ({"height": -3}, "height"),
        ({"width": 100000}, "width"), ({"target": (0, 0, 0)}, "target"), ({"up": (0, 0, 2)}, "up"),
        ({"position": (0, float("nan"), 0)}, "position"), ({"projection": "fisheye"}, "projection"),
        ({"width": 2.5}, "width"),
    ],
)
def test_bad_camera_parameters_name_the_field(kwargs, field):
    with pytest.raises(CameraError, match=f"camera.{field}"):
        Camera(**kwargs)
