"""Pixel sets (aliasing.pixel_sets): the edge band of a silhouette, against its signed distance."""

import numpy as np
import pytest

from aliasing.camera import Camera
from aliasing.errors import AliasingError
from aliasing.geometry import Mesh
from aliasing.metrics import measure, rmse
from aliasing.pixel_sets import PIXEL_SETS, edge_mask, pixel_set_mask
from aliasing.raster import rasterize

W, H, Z = 64, 48, 2.0


def _half_plane(cam, p0, theta, depth=Z, far=4000.0):
    """A quad at constant depth covering the screen half-plane n . (q - p0) > 0 (q = (col, row)
    in pixels, n = (cos theta, sin theta)), its other edges far outside the frame."""
    n = np.array([np.cos(theta), np.sin(theta)])
    t = np.array([-n[1], n[0]])
    screen = [p0 - far * t, p0 + far * t, p0 + far * t + far * n, p0 - far * t + far * n]
    h = cam.focal_px
    pos = [np.asarray(cam.position) + ((c - W / 2) * depth / h) * cam.right + ((H / 2 - r) * depth / h) * cam.true_up
           + depth * cam.forward for c, r in screen]  # camera space (x right, y up, z forward) to world
    return Mesh(np.array(pos), np.zeros((4, 2)), np.array([[0, 1, 2], [0, 2, 3]])), n


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_the_edge_band_of_a_plane_edge_is_its_signed_distance_band(seed):
    """A straight plane edge at a random sub-pixel offset and angle: a pixel is an edge pixel
    exactly when a neighbour centre lies across the line, |d| < |n_x| + |n_y| (d the centre's
    signed distance), and so every pixel the edge passes through (|d| < (|n_x| + |n_y|) / 2) is
    one and none is interior. Pixels on the frame's border are left out of the oracle (they have
    fewer neighbours)."""
    rng = np.random.default_rng(seed)
    cam = Camera(width=W, height=H, fov_y=60)
    p0 = np.array([W / 2, H / 2]) + rng.uniform(-5, 5, 2)
    mesh, n = _half_plane(cam, p0, rng.uniform(0, 2 * np.pi))
    frags = rasterize(mesh, cam)
    rows, cols = np.mgrid[0:H, 0:W]
    d = (cols + 0.5 - p0[0]) * n[0] + (rows + 0.5 - p0[1]) * n[1]
    assert np.array_equal(frags.mask, d > 0)  # the rasterizer covers the centres on the plane's side
    reach = abs(n[0]) + abs(n[1])
    inner = np.zeros((H, W), bool)
    inner[1:-1, 1:-1] = True
    edges = pixel_set_mask(frags.object_id, "edges")
    assert np.array_equal(edges[inner], (np.abs(d) < reach)[inner])
    crossed = np.abs(d) < reach / 2
    assert crossed.sum() > W / 2 and np.all(edges[crossed & inner])
    interior = pixel_set_mask(frags.object_id, "interior")
    assert not np.any(interior & crossed) and np.all(interior <= frags.mask)
    everything = pixel_set_mask(frags.object_id, "all")
    assert np.array_equal(everything, interior | edges) and not np.any(interior & edges)
    assert np.array_equal(everything[inner], ((d > 0) | edges)[inner])


def test_two_objects_meet_at_an_edge_and_an_uncovered_frame_has_no_pixel():
    ids = np.full((6, 8), -1)
    ids[:, :4] = 0
    ids[:, 4:] = 1  # two objects side by side, no background
    e = edge_mask(ids)
    assert np.array_equal(np.nonzero(e.any(axis=0))[0], [3, 4]) and e[:, 3:5].all()
    assert pixel_set_mask(ids, "interior").sum() == 6 * 6
    empty = np.full((5, 5), -1)
    assert not any(pixel_set_mask(empty, s).any() for s in PIXEL_SETS)
    with pytest.raises(AliasingError, match="unknown pixel set 'edge'.*edges"):
        pixel_set_mask(ids, "edge")


def test_metrics_count_the_set_they_are_asked_for():
    """A frame wrong only at the silhouette: no error in the interior (the default columns), all
    of it in the edges' columns; each column is the metric over its set's mask."""
    cam = Camera(width=W, height=H, fov_y=60)
    mesh, _ = _half_plane(cam, np.array([W / 2 + 0.3, H / 2 - 0.2]), 0.4)
    frags = rasterize(mesh, cam)
    rng = np.random.default_rng(5)
    ref = np.where(frags.mask[..., None], rng.uniform(0.2, 0.8, (H, W, 3)), 0.0)
    edges = pixel_set_mask(frags.object_id, "edges")
    frame = ref.copy()
    frame[edges] = 1.0 - frame[edges]
    row = measure(["rmse", "psnr", "ssim", "aliasing_error"], frame, ref, frags, (1, 1), pixel_sets=["edges", "all"])
    assert row["pixel_set"] == "interior" and row["rmse"] == 0.0 and row["psnr"] == np.inf
    assert row["pixels"] == pixel_set_mask(frags.object_id, "interior").sum() and row["edge_px"] == edges.sum()
    assert row["pixels_edges"] == edges.sum() and row["pixels_all"] == row["pixels"] + row["pixels_edges"]
    assert row["rmse_edges"] == pytest.approx(rmse(frame, ref, edges), rel=1e-12) and row["rmse_edges"] > 0.1
    assert 0 < row["rmse_all"] < row["rmse_edges"]
    # a facing plane of one cell per texture: no pixel is under-sampled, and the note says so
    assert np.isnan(row["aliasing_error"]) and "aliasing_error: NaN, no under-sampled pixel" in row["notes"]
    assert "aliasing_error_edges: NaN" in row["notes"]
