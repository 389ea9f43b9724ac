"""Perspective-correct interpolation and the exact Jacobian against analytic oracles."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aliasing.camera import Camera
from aliasing.errors import SceneError
from aliasing.geometry import Mesh, checker_plane
from aliasing.geometry.primitives import checker_plane_frame
from aliasing.raster import rasterize
from aliasing.raster.interpolate import perspective_barycentrics


@settings(max_examples=300, deadline=None)
@given(a0s=st.floats(0, 1), t=st.floats(0, 1), z=st.tuples(*[st.floats(0.01, 100)] * 3))
def test_formula_solves_the_notes_linear_system(a0s, t, z):
    """The closed form equals the solution of the 2 x 2 system
    [[z0 + (z2-z0) a'0, (z2-z1) a'0], [(z2-z0) a'1, z1 + (z2-z1) a'1]] alpha = z2 alpha'."""
    a1s = (1 - a0s) * t
    z0, z1, z2 = z
    m = np.array([[z0 + (z2 - z0) * a0s, (z2 - z1) * a0s], [(z2 - z0) * a1s, z1 + (z2 - z1) * a1s]])
    want = np.linalg.solve(m, z2 * np.array([a0s, a1s]))
    got = perspective_barycentrics(a0s, a1s, z0, z1, z2)
    # the system's condition number is at most max(z)/min(z) <= 1e4: 1e4 * eps bounds the difference
    np.testing.assert_allclose(got, want, rtol=0, atol=1e4 * 4 * np.finfo(float).eps)
    # and it inverts the forward map alpha' = (z0 a0, z1 a1) / (a0 (z0-z2) + a1 (z1-z2) + z2)
    a0, a1 = got
    den = a0 * (z0 - z2) + a1 * (z1 - z2) + z2
    np.testing.assert_allclose([z0 * a0 / den, z1 * a1 / den], [a0s, a1s], atol=1e-9)


def _ray_barycentrics(cam, tri_cam, cols, rows):
    """World-space barycentrics of the intersection of pixel rays with a camera-space triangle."""
    o, d = cam.pixel_ray(cols, rows)
    p0, p1, p2 = tri_cam
    e1, e2 = p1 - p0, p2 - p0
    n = np.cross(e1, e2)
    t = ((p0 - o) @ n) / (d @ n)
    x = o + t[:, None] * d
    # solve x - p0 = a1 e1 + a2 e2 in the plane (least squares, exact for points on it)
    m = np.stack([e1, e2], 1)
    sol = np.linalg.lstsq(m, (x - p0).T, rcond=None)[0].T
    return np.stack([1 - sol[:, 0] - sol[:, 1], sol[:, 0], sol[:, 1]], 1), x


@pytest.mark.parametrize("seed", range(6))
def test_perspective_barycentrics_at_pixel_centres_match_ray_intersection(seed):
    """The rasterizer's alpha at each pixel centre is the world-space barycentric of the point the
    pixel's ray hits, to 1e-9 (the formula reproduced per pixel)."""
    rng = np.random.default_rng(seed)
    cam = Camera(width=64, height=64, fov_y=70)
    z = rng.uniform(0.5, 20, 3)
    xy = rng.uniform(-0.7, 0.7, (3, 2)) * z[:, None]
    tri = np.column_stack([xy, z])
    f = rasterize(Mesh(cam.to_world(tri), np.zeros((3, 2)), [[0, 1, 2]]), cam)
    rows, cols = np.nonzero(f.mask)
    assert len(rows) > 20
    want, _ = _ray_barycentrics(cam, tri, cols + 0.5, rows + 0.5)
    np.testing.assert_allclose(f.bary[rows, cols], want, rtol=0, atol=1e-9)
    np.testing.assert_allclose(f.bary[f.mask].sum(axis=1), 1.0, atol=1e-15)


def _plane_uv(cam, mesh_kwargs, cols, rows):
    """Analytic uv: intersect each pixel ray with the study plane, then the plane's (s, t) -> uv."""
    centre, e_s, e_t, normal = checker_plane_frame(cam, distance=mesh_kwargs["distance"], obliquity=mesh_kwargs["obliquity"])
    o, d = cam.pixel_ray(cols, rows)
    d_world = d @ np.stack([cam.right, cam.true_up, cam.forward])
    eye = np.asarray(cam.position)
    t = ((centre - eye) @ normal) / (d_world @ normal)
    x = eye + t[:, None] * d_world
    s, tt = (x - centre) @ e_s, (x - centre) @ e_t
    k = mesh_kwargs["repeats"] / mesh_kwargs["size"]
    phi = math.radians(mesh_kwargs.get("rotation", 0.0))
    u = k * (math.cos(phi) * s - math.sin(phi) * tt) + mesh_kwargs["repeats"] / 2
    v = k * (math.sin(phi) * s + math.cos(phi) * tt) + mesh_kwargs["repeats"] / 2
    return np.stack([u, v], 1), x


@pytest.mark.parametrize("obliquity, rotation", [(0, 0), (45, 0), (75, 30), (85, 10)])
def test_uv_on_tilted_plane_equals_ray_plane_intersection(obliquity, rotation):
    cam = Camera(position=(0.5, 1, -2), target=(0.3, 0.9, 3), width=96, height=80, fov_y=60)
    kw = dict(size=30.0, repeats=10.0, distance=4.0, obliquity=obliquity, rotation=rotation)
    f = rasterize(checker_plane(cam, **kw, subdivisions=2), cam)
    rows, cols = np.nonzero(f.mask)
    assert len(rows) > 1000
    want, x = _plane_uv(cam, kw, cols + 0.5, rows + 0.5)
    # |uv| <= 30 and a pixel ray's conditioning grows like 1/cos(obliquity); 1e-9 leaves 1e3x margin
    np.testing.assert_allclose(f.uv[rows, cols], want, rtol=0, atol=1e-9)
    z = cam.to_camera(x)[:, 2]
    np.testing.assert_allclose(f.z[rows, cols], z, rtol=1e-12)
    np.testing.assert_allclose(f.depth[rows, cols], cam.depth(z), rtol=1e-12)


def test_affine_interpolation_fails_the_plane_test_when_depth_ratio_is_10():
    cam = Camera(width=64, height=64, fov_y=60)
    # one triangle with depths 1 and 10: affine uv shows the affine distortion
    tri = np.array([[-0.5, -0.5, 1.0], [5.0, -5.0, 10.0], [-5.0, 5.0, 10.0]])
    uv = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    m = Mesh(cam.to_world(tri), uv, [[0, 1, 2]])
    persp = rasterize(m, cam)
    affine = rasterize(m, cam, "affine")
    rows, cols = np.nonzero(persp.mask)
    bary, _ = _ray_barycentrics(cam, tri, cols + 0.5, rows + 0.5)
    want = bary @ uv
    np.testing.assert_allclose(persp.uv[rows, cols], want, atol=1e-9)
    err = np.abs(affine.uv[rows, cols] - want).max()
    assert err > 0.1, err  # fails the 1e-9 test by eight orders of magnitude
    np.testing.assert_array_equal(affine.mask, persp.mask)  # coverage and depth do not change
    np.testing.assert_allclose(affine.depth[persp.mask], persp.depth[persp.mask], rtol=1e-12)


def test_affine_equals_perspective_at_constant_depth():
    cam = Camera(width=32, height=32)
    m = checker_plane(cam, size=1.0, repeats=2.0, distance=2.0, obliquity=0.0)
    a, p = rasterize(m, cam, "affine"), rasterize(m, cam)
    np.testing.assert_allclose(a.uv[a.mask], p.uv[p.mask], atol=1e-12)
    np.testing.assert_allclose(a.duv[a.mask], p.duv[p.mask], atol=1e-12)


@pytest.mark.parametrize("interp", ["perspective", "affine"])
@pytest.mark.parametrize("obliquity", [20.0, 70.0, 87.0])
def test_jacobian_is_the_exact_derivative(interp, obliquity):
    """J from the kernel equals the derivative of the analytic map (x, y) -> (u, v) by a central
    difference with step 1e-3 px: truncation error h^2/6 |u'''| plus rounding eps |u| / h."""
    cam = Camera(width=64, height=48, fov_y=50)
    kw = dict(size=8.0, repeats=8.0, distance=6.0, obliquity=obliquity)  # no clipping: one affine map per triangle
    f = rasterize(checker_plane(cam, **kw), cam, interp)
    rows, cols = np.nonzero(f.mask)
    x, y = cols + 0.5, rows + 0.5
    h = 1e-3
    if interp == "perspective":
        fun = lambda xx, yy: _plane_uv(cam, kw, xx, yy)[0]
    else:  # affine: uv is exactly affine per triangle, so any two points of it give J
        fun = None
    if fun is not None:
        dx = (fun(x + h, y) - fun(x - h, y)) / (2 * h)
        dy = (fun(x, y + h) - fun(x, y - h)) / (2 * h)
        want = np.stack([np.stack([dx[:, 0], dy[:, 0]], 1), np.stack([dx[:, 1], dy[:, 1]], 1)], 1)
        scale = np.abs(want).max(axis=(1, 2), keepdims=True)
        np.testing.assert_allclose(f.duv[rows, cols] / scale, want / scale, atol=1e-6)
    else:
        # neighbouring covered pixels on the same triangle differ by exactly J times the step
        same = (f.triangle_id[:, 1:] == f.triangle_id[:, :-1]) & f.mask[:, 1:] & f.mask[:, :-1]
        du = f.uv[:, 1:][same] - f.uv[:, :-1][same]
        np.testing.assert_allclose(du, f.duv[:, :-1][same][:, :, 0], atol=1e-12)


def test_bad_interpolation_name():
    with pytest.raises(SceneError, match="interpolation must be one of perspective, affine"):
        rasterize(checker_plane(Camera()), Camera(), "linear")
