"""Coverage: top-left rule, shared edges, fans, degenerate triangles, near-plane clipping."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aliasing.camera import Camera
from aliasing.geometry import Mesh
from aliasing.raster import rasterize
from conftest import coverage_count, pixel_camera, points_in_polygon, screen_to_world


def _centres(cam):
    r, c = np.mgrid[0 : cam.height, 0 : cam.width]
    return c + 0.5, r + 0.5


def _check_partition(cam, quad_screen, tris, z):
    pos = screen_to_world(cam, quad_screen[:, 0], quad_screen[:, 1], z)
    count = coverage_count(cam, pos, tris)
    assert count.max() == 1, "a pixel centre was covered twice"
    px, py = _centres(cam)
    side = points_in_polygon(quad_screen, px, py)
    assert np.all(count[side == 1] == 1), "a pixel centre inside the quad was missed"
    assert np.all(count[side == -1] == 0), "a pixel centre outside the quad was covered"
    return count


QUADS = {
    # axis-aligned on whole pixels: the diagonal passes through pixel centres, the edges between them
    "aligned": np.array([[8.0, 8.0], [40.0, 8.0], [40.0, 40.0], [8.0, 40.0]]),
    # through pixel centres: the outline itself is on ties
    "on_centres": np.array([[8.5, 8.5], [40.5, 8.5], [40.5, 40.5], [8.5, 40.5]]),
    "skewed": np.array([[5.25, 3.5], [42.5, 9.5], [38.5, 44.5], [2.5, 30.5]]),
}


@pytest.mark.parametrize("quad", list(QUADS))
@pytest.mark.parametrize("diagonal", [0, 1])
@pytest.mark.parametrize("winding", ["ccw", "cw"])
def test_shared_edge_covered_exactly_once(quad, diagonal, winding):
    cam = pixel_camera()
    q = QUADS[quad]
    tris = np.array([[0, 1, 2], [0, 2, 3]]) if diagonal == 0 else np.array([[0, 1, 3], [1, 2, 3]])
    if winding == "cw":
        tris = tris[:, ::-1]
    _check_partition(cam, q, tris, np.ones(4))
    # mixed windings too
    _check_partition(cam, q, np.array([tris[0], tris[1][::-1]]), np.ones(4))


@settings(max_examples=40, deadline=None)
@given(z=st.lists(st.floats(0.1, 4.0), min_size=4, max_size=4), quad=st.sampled_from(list(QUADS)), diagonal=st.integers(0, 1))
def test_random_depth_does_not_change_coverage(z, quad, diagonal):
    """Depth only moves fragments along their pixel's ray (orthographic here, so the screen
    position is exactly the same): coverage is unchanged and still a partition."""
    cam = pixel_camera()
    tris = np.array([[0, 1, 2], [0, 2, 3]]) if diagonal == 0 else np.array([[0, 1, 3], [1, 2, 3]])
    flat = _check_partition(cam, QUADS[quad], tris, np.ones(4))
    deep = _check_partition(cam, QUADS[quad], tris, np.array(z))
    np.testing.assert_array_equal(flat, deep)


@pytest.mark.parametrize("seed", range(4))
def test_random_depth_perspective_shared_edges(seed):
    """Perspective camera, random depth per vertex: a random quad split along a diagonal still
    covers each pixel centre at most once, and the union has no holes along the diagonal."""
    rng = np.random.default_rng(seed)
    cam = Camera(width=48, height=48, fov_y=60)
    z = rng.uniform(0.1, 4.0, 4)
    ang = np.sort(rng.uniform(0, 2 * np.pi, 4))
    xy = np.stack([np.cos(ang), np.sin(ang)], 1) * 0.5 * z[:, None]
    pos = cam.to_world(np.column_stack([xy, z]))
    count = coverage_count(cam, pos, [[0, 1, 2], [0, 2, 3]])
    assert count.max() == 1
    screen = cam.project(np.column_stack([xy, z]))
    px, py = _centres(cam)
    side = points_in_polygon(screen, px, py)
    assert np.all(count[side == 1] == 1) and np.all(count[side == -1] == 0)


@pytest.mark.parametrize("centre", [(24.5, 24.5), (24.0, 24.0), (23.7, 24.2)])
def test_fan_of_64_triangles_covers_each_pixel_once(centre):
    cam = pixel_camera()
    k = 64
    ang = np.arange(k) * 2 * np.pi / k
    ring = np.stack([centre[0] + 20 * np.cos(ang), centre[1] + 20 * np.sin(ang)], 1)
    screen = np.vstack([centre, ring])
    tris = np.array([[0, 1 + i, 1 + (i + 1) % k] for i in range(k)])
    pos = screen_to_world(cam, screen[:, 0], screen[:, 1], np.ones(len(screen)))
    count = coverage_count(cam, pos, tris)
    assert count.max() == 1
    px, py = _centres(cam)
    side = points_in_polygon(ring, px, py)
    assert np.all(count[side == 1] == 1)
    assert np.all(count[side == -1] == 0)
    # the fan centre itself, when it is a pixel centre, is covered once
    if centre == (24.5, 24.5):
        assert count[24, 24] == 1


@pytest.mark.parametrize(
    "screen",
    [
        [[10.0, 10.0], [10.0, 10.0], [30.0, 20.0]],  # repeated vertex
        [[10.0, 10.0], [10.0, 10.0], [10.0, 10.0]],  # all the same
        [[5.5, 5.5], [20.5, 20.5], [40.5, 40.5]],  # collinear through pixel centres
        [[5.5, 10.5], [20.5, 10.5], [40.5, 10.5]],  # collinear along a row of centres
        [[5.0, 10.5], [40.0, 10.5 + 1e-14], [20.0, 10.5]],  # sliver
    ],
)
def test_degenerate_triangles_give_no_pixels_and_no_nan(screen):
    cam = pixel_camera()
    s = np.array(screen)
    pos = screen_to_world(cam, s[:, 0], s[:, 1], [1.0, 2.0, 3.0])
    f = rasterize(Mesh(pos, np.ones((3, 2)), [[0, 1, 2]]), cam)
    assert not f.mask.any()
    for a in (f.uv, f.duv, f.bary):
        assert np.all(np.isfinite(a))


def _covered_by_ray(cam, tri_cam, margin):
    """Pixels whose centre ray hits the camera-space triangle at z >= near + margin (1), misses
    it or hits it behind (-1), or is within ``margin`` of deciding (0). Analytic oracle."""
    px, py = _centres(cam)
    o, d = cam.pixel_ray(px.ravel(), py.ravel())
    p0, p1, p2 = tri_cam
    n = np.cross(p1 - p0, p2 - p0)
    t = ((p0 - o) @ n) / (d @ n)
    x = o + t[:, None] * d
    # barycentric sign test in 3D
    def side(a, b):
        return np.cross(b - a, x - a) @ n / np.linalg.norm(n) / np.linalg.norm(b - a)
    e = np.stack([side(p0, p1), side(p1, p2), side(p2, p0)])
    zin = x[:, 2] - cam.near
    good = np.all(e > margin, axis=0) & (zin > margin)
    bad = np.any(e < -margin, axis=0) | (zin < -margin)
    return np.where(good, 1, np.where(bad, -1, 0)).reshape(px.shape), x.reshape(px.shape + (3,))


@pytest.mark.parametrize(
    "tri",
    [
        [[-1.0, -1.0, 2.0], [1.0, -1.0, 2.0], [0.0, 0.5, -1.0]],  # one vertex behind the eye
        [[-1.0, -0.5, 2.0], [1.0, -1.0, -1.0], [0.2, 0.5, -3.0]],  # two behind
        [[-1.0, -0.8, 2.0], [1.0, -0.8, 2.0], [0.0, -0.8, 0.0]],  # a vertex at z = 0 exactly
        [[-1.0, -0.3, 0.0], [1.0, -0.3, 0.0], [0.0, -0.3, 3.0]],  # two at z = 0
        [[-3.0, -0.6, 0.05], [3.0, -0.6, 0.05], [0.0, -0.6, 0.01]],  # a vertex exactly on the near plane
    ],
)
def test_near_plane_clipping(tri):
    cam = Camera(width=64, height=64, fov_y=90, near=0.05, far=100)
    tri = np.array(tri)
    uv = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    f = rasterize(Mesh(cam.to_world(tri), uv, [[0, 1, 2]]), cam)
    for a in (f.uv, f.duv, f.bary):
        assert np.all(np.isfinite(a))
    oracle, x = _covered_by_ray(cam, tri, 1e-9)
    assert np.all(f.mask[oracle == 1]) and not np.any(f.mask[oracle == -1])
    # what is drawn is the part of the triangle in front of the near plane, at the right depth
    np.testing.assert_allclose(f.z[f.mask], x[f.mask][:, 2], rtol=1e-9)
    assert np.all(f.z[f.mask] >= cam.near * (1 - 1e-12))


def test_camera_behind_everything_gives_an_empty_frame():
    cam = Camera(width=16, height=16)
    tri = np.array([[-1.0, -1.0, -2.0], [1.0, -1.0, -2.0], [0.0, 1.0, -3.0]])
    f = rasterize(Mesh(cam.to_world(tri), np.zeros((3, 2)), [[0, 1, 2]]), cam)
    assert not f.mask.any() and np.all(np.isinf(f.depth))


def test_z_buffer_keeps_the_nearer_triangle_and_far_plane_discards():
    cam = pixel_camera(16, 16)
    quad = lambda z: screen_to_world(cam, [2, 14, 14, 2], [2, 2, 14, 14], [z] * 4)
    tris = [[0, 1, 2], [0, 2, 3]]
    near, far_ = Mesh(quad(1.0), np.zeros((4, 2)), tris), Mesh(quad(2.0), np.ones((4, 2)), tris)
    for order in ([near, far_], [far_, near]):
        f = rasterize(order, cam)
        ids = f.object_id[f.mask]
        assert np.all(ids == order.index(near))
    behind = Mesh(quad(200.0), np.zeros((4, 2)), tris)
    assert not rasterize(behind, cam).mask.any()


def _frames_equal(a, b):
    """The buffers both frames hold are equal (a frame without a depth test has no depth)."""
    for name in ("mask", "depth", "triangle_id", "object_id", "uv", "duv"):
        if getattr(a, name) is None or getattr(b, name) is None:
            assert name == "depth" or (getattr(a, name) is None and getattr(b, name) is None), name
            continue
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


@pytest.mark.parametrize("interpolation", ["perspective", "affine"])
@pytest.mark.parametrize("seed", range(6))
def test_span_path_equals_the_per_pixel_path(seed, interpolation):
    """Without a depth test and without extras the kernel writes each row's exact span without a
    per-pixel branch; with them it tests every pixel. On scenes where no fragments overlap
    (random perspective quads, a 64-triangle fan, a floor crossing the far plane, where spans
    end at the far test), perspective and orthographic, with and without the Jacobian, both give
    the same frame bit for bit and the same counters."""
    rng = np.random.default_rng(seed)
    cam = Camera(width=97, height=61, fov_y=60, near=0.05, far=6.0)
    z = rng.uniform(0.1, 9.0, 4)  # some vertices beyond the far plane
    ang = np.sort(rng.uniform(0, 2 * np.pi, 4))
    xy = np.stack([np.cos(ang), np.sin(ang)], 1) * 0.6 * z[:, None]
    quad = Mesh(cam.to_world(np.column_stack([xy, z])), rng.random((4, 2)), [[0, 1, 2], [0, 2, 3]])
    k = 64
    a = np.arange(k) * 2 * np.pi / k
    ring = np.column_stack([0.4 * np.cos(a), 0.3 * np.sin(a), rng.uniform(1.0, 3.0, k)])
    fan = Mesh(cam.to_world(np.vstack([[0.0, 0.0, 2.0], ring])), rng.random((k + 1, 2)),
               [[0, 1 + i, 1 + (i + 1) % k] for i in range(k)])
    floor = Mesh(cam.to_world(np.array([[-3.0, -1.2, 0.2], [3.0, -1.2, 0.2], [3.0, 0.6, 12.0], [-3.0, 0.6, 12.0]])),  # rising: seen by both cameras
                 np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 9.0], [0.0, 9.0]]), [[0, 1, 2], [0, 2, 3]])
    ortho = Camera(width=97, height=61, near=0.05, far=6.0, projection="orthographic", ortho_height=3.0)
    for camera in (cam, ortho):
        assert rasterize(fan, camera).mask.any() and rasterize(floor, camera).mask.any()
        for mesh in (quad, fan, floor):
            for jacobian in (True, False):
                c_checked, c_span = {}, {}
                checked = rasterize(mesh, camera, interpolation, jacobian=jacobian, depth_test=True, extras=True, counters=c_checked)
                span = rasterize(mesh, camera, interpolation, jacobian=jacobian, depth_test=False, extras=False, counters=c_span)
                _frames_equal(checked, span)
                assert span.depth is None and checked.depth is not None  # a z-buffer only with the depth test
                assert c_span["pixels_written"] == c_checked["pixels_written"] == span.mask.sum()
                assert c_span["perspective_pixels"] == c_checked["perspective_pixels"]
