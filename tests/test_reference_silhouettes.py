"""The reference at silhouettes and overlaps: every pixel is the box average of what it sees.

Oracles: closed-form coverage of straight edges (orthographic cameras whose projection is exact,
`conftest.pixel_camera`), and an independent brute-force renderer written here: rays cast through
64 x 64 jittered points per pixel (`Camera.pixel_ray`), intersected with every triangle in camera
space (Moller-Trumbore, nearest hit between the near and far planes), coloured by the texture's
cells at the hit's barycentric (u, v). It shares no code with the reference's screen-space maps.
"""

import numpy as np
import pytest

from aliasing.camera import Camera
from aliasing.geometry import Mesh, checker_plane
from aliasing.raster import rasterize
from aliasing.reference import reference_image
from aliasing.texture import Texture, checkerboard
from conftest import pixel_camera, screen_to_world

BG = (0.25, 0.5, 0.125)


def _constant(value):
    return Texture(np.full((4, 4, 3), value))


def _quad(cam, corners, z, uv=None):
    """A quad whose corners project to the screen points ``corners`` (4, 2) at depth z."""
    corners = np.asarray(corners, float)
    pos = screen_to_world(cam, corners[:, 0], corners[:, 1], np.broadcast_to(z, 4))
    uv = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]) if uv is None else uv
    return Mesh(pos, uv, [[0, 1, 2], [0, 2, 3]])


def _ref(cam, meshes, textures, background=BG, **kw):
    f = rasterize(meshes, cam)
    stats = {}
    img = reference_image(f, meshes, cam, textures, background, stats=stats, **kw)
    return img, stats, f


def _covered_fraction(x_top, x_bottom, cols, row):
    """Fraction of pixel (c, row) right of the line from (x_top, row) to (x_bottom, row + 1): the
    integral over y of clamp(c + 1 - x(y), 0, 1), x linear in y; the integrand is piecewise linear
    with kinks where x(y) crosses c or c + 1, so the trapezoid rule on those pieces is exact."""
    out = []
    for c in cols:
        ys = [0.0, 1.0]
        dx = x_bottom - x_top
        for k in (c, c + 1):
            if dx != 0 and 0 < (k - x_top) / dx < 1:
                ys.append((k - x_top) / dx)
        ys = np.sort(ys)
        f = np.clip(c + 1 - (x_top + dx * ys), 0.0, 1.0)
        out.append(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(ys)))
    return np.array(out)


def test_half_covered_pixel_of_a_constant_texture_is_the_coverage_weighted_mix():
    cam = pixel_camera(8, 8)
    # the plane's left edge runs through the pixel centres of column 3: columns 0-2 see only the
    # background, column 3 half, columns 4-7 all of the plane
    mesh = _quad(cam, [[3.5, -2.0], [10.0, -2.0], [10.0, 10.0], [3.5, 10.0]], 5.0)
    img, stats, _ = _ref(cam, [mesh], [_constant(0.625)])
    want = {0: BG, 3: 0.5 * 0.625 + 0.5 * np.array(BG), 5: (0.625,) * 3}
    for col, colour in want.items():
        np.testing.assert_allclose(img[:, col], np.broadcast_to(colour, (8, 3)), atol=1e-9)  # rounding only
    np.testing.assert_allclose(stats["coverage"][:, 3], 0.5, atol=1e-12)
    assert stats["fallbacks"] == 0 and stats["max_error_bound"] == 0.0 and stats["edge_pixels"] == 8


def test_plane_edge_at_a_random_sub_pixel_offset_and_slope():
    rng = np.random.default_rng(17)
    cam = pixel_camera(16, 16)
    for _ in range(5):
        x0 = 4.0 + rng.uniform(0.0, 1.0)          # where the edge meets row 0's top ...
        slope = rng.uniform(-0.4, 0.4)            # ... and its run per row
        top, bottom = x0 - 20 * slope, x0 + 36 * slope   # the edge's ends above and below the frame
        mesh = _quad(cam, [[top, -20.0], [40.0, -20.0], [40.0, 36.0], [bottom, 36.0]], 7.0)
        img, stats, _ = _ref(cam, [mesh], [_constant(0.8)])
        for r in range(16):
            frac = _covered_fraction(x0 + r * slope, x0 + (r + 1) * slope, range(16), r)
            want = frac[:, None] * 0.8 + (1 - frac[:, None]) * np.array(BG)
            np.testing.assert_allclose(img[r], want, atol=1e-9)
        assert stats["fallbacks"] == 0


def test_two_overlapping_planes_nearer_one_wins_the_shared_part():
    rng = np.random.default_rng(5)
    cam = pixel_camera(12, 12)
    a, b = 5.0 + rng.uniform(), 6.0 + rng.uniform()  # plane A covers x < a, plane B (nearer) y < b
    far = _quad(cam, [[-5.0, -5.0], [a, -5.0], [a, 20.0], [-5.0, 20.0]], 9.0)
    near = _quad(cam, [[-5.0, -5.0], [20.0, -5.0], [20.0, b], [-5.0, b]], 4.0)
    ca, cb = 0.9, 0.3
    fx = np.clip(a - np.arange(12), 0, 1)   # fraction of each column left of x = a
    fy = np.clip(b - np.arange(12), 0, 1)   # fraction of each row above y = b
    for order in ((far, near), (near, far)):  # scene order does not matter, depth does
        texs = [_constant(ca), _constant(cb)] if order[0] is far else [_constant(cb), _constant(ca)]
        img, stats, _ = _ref(cam, list(order), texs)
        bg = np.array(BG)
        want = (fy[:, None, None] * cb + (1 - fy[:, None, None]) * (fx[None, :, None] * ca + (1 - fx[None, :, None]) * bg))
        np.testing.assert_allclose(img, want, atol=1e-9)
        assert stats["fallbacks"] == 0


# ---------------------------------------------------------------------------------------------
# the brute-force oracle
# ---------------------------------------------------------------------------------------------


def _cast(cam, meshes, textures, background, cols, rows):
    """Colour seen along the rays through pixel positions (cols, rows): nearest hit with
    near <= z <= far over every triangle, its texture's cell at the hit's (u, v)."""
    o, d = cam.pixel_ray(cols, rows)
    best = np.full(cols.shape, np.inf)
    colour = np.broadcast_to(np.asarray(background, float), cols.shape + (3,)).copy()
    for mesh, tex in zip(meshes, textures):
        pos, uv = mesh.corners()
        cells = tex.cells()
        nv, nu = cells.shape[:2]
        p = cam.to_camera(pos.reshape(-1, 3)).reshape(-1, 3, 3)
        for t in range(len(p)):
            e1, e2 = p[t, 1] - p[t, 0], p[t, 2] - p[t, 0]
            pv = np.cross(d, e2)
            det = pv @ e1
            with np.errstate(divide="ignore", invalid="ignore"):
                inv = 1.0 / det
                s = o - p[t, 0]
                a1 = np.einsum("...k,...k->...", s, pv) * inv
                qv = np.cross(s, e1)
                a2 = np.einsum("...k,...k->...", qv, d) * inv
                lam = (qv @ e2) * inv
            z = o[..., 2] + lam * d[..., 2]
            hit = (a1 >= 0) & (a2 >= 0) & (a1 + a2 <= 1) & (z >= cam.near) & (z <= cam.far) & (z < best)
            u = uv[t, 0, 0] + a1 * (uv[t, 1, 0] - uv[t, 0, 0]) + a2 * (uv[t, 2, 0] - uv[t, 0, 0])
            v = uv[t, 0, 1] + a1 * (uv[t, 1, 1] - uv[t, 0, 1]) + a2 * (uv[t, 2, 1] - uv[t, 0, 1])
            i = np.floor(np.where(hit, u, 0) * nu).astype(np.int64) % nu   # the tests' textures repeat
            j = np.floor(np.where(hit, v, 0) * nv).astype(np.int64) % nv
            colour[hit] = cells[j[hit], i[hit], :3]
            best = np.where(hit, z, best)
    return colour


def _supersample(cam, meshes, textures, background, n=64, seed=0):
    """(estimate, its standard-deviation bound) per pixel from n x n jittered samples. A stratum
    whose four corners see one colour contributes no variance (barring a feature smaller than a
    stratum); one that does has variance at most dc^2 / 4 (dc the colour range), so the
    estimator's variance is at most (straddling strata) x dc^2 / 4 / n^4."""
    rng = np.random.default_rng(seed)
    h, w = cam.height, cam.width
    est = np.zeros((h, w, 3))
    sd = np.zeros((h, w))
    g = np.arange(n)
    cells = np.concatenate([t.cells()[..., :3].reshape(-1) for t in textures] + [np.asarray(background, float)])
    dc = cells.max() - cells.min()
    for r in range(h):
        cols = np.arange(w)[:, None, None] + (g[None, None, :] + rng.random((w, n, n))) / n
        rows = r + (g[None, :, None] + rng.random((w, n, n))) / n
        est[r] = _cast(cam, meshes, textures, background, cols, rows).mean(axis=(1, 2))
        kc = np.arange(w)[:, None, None] + np.arange(n + 1)[None, None, :] / n
        kr = r + np.arange(n + 1)[None, :, None] / n + 0 * kc
        corner = _cast(cam, meshes, textures, background, kc + 0 * kr, kr)[..., 0]
        straddle = ((corner[:, 1:, 1:] != corner[:, :-1, 1:]) | (corner[:, 1:, 1:] != corner[:, 1:, :-1])
                    | (corner[:, :-1, :-1] != corner[:, :-1, 1:]) | (corner[:, :-1, :-1] != corner[:, 1:, :-1]))
        sd[r] = np.sqrt(straddle.sum(axis=(1, 2)) * dc**2 / 4) / n**2
    return est, sd


def _silhouette_scene():
    """Two checker planes seen in perspective: a tilted, rotated one that ends inside the frame,
    and a second one piercing it (their intersection line is a visibility edge), on a grey."""
    cam = Camera(width=20, height=20, fov_y=50)
    a = checker_plane(cam, size=1.6, repeats=1.0, distance=2.0, obliquity=55.0, rotation=20.0)
    b = checker_plane(cam, size=1.2, repeats=1.0, distance=2.2, obliquity=35.0, rotation=-10.0)
    b = Mesh(b.positions * np.array([1.0, -1.0, 1.0]) + np.array([0.35, -0.1, 0.0]), b.uv, b.triangles)  # tilted the other way
    return cam, [a, b], [checkerboard(32, 4), checkerboard(32, 6, colors=((0.2, 0.6, 0.9), (0.9, 0.1, 0.3)))]


def test_reference_matches_brute_force_supersampling_on_every_pixel_of_a_scene_with_silhouettes():
    cam, meshes, textures = _silhouette_scene()
    img, stats, f = _ref(cam, meshes, textures)
    est, sd = _supersample(cam, meshes, textures, BG)
    assert stats["fallbacks"] == 0 and stats["edge_pixels"] > 20
    # every pixel within 5 of the estimator's standard-deviation bounds (a 1-in-1e6 chance per
    # pixel and channel), plus the rounding of float64 sums
    err = np.abs(img - est).max(axis=2)
    assert np.all(err <= 5 * sd + 1e-9), (err.max(), np.unravel_index(np.argmax(err - 5 * sd), err.shape))
    # and the reference is not the old centre-sample answer at the silhouette pixels
    edge = (stats["coverage"] > 0.05) & (stats["coverage"] < 0.95)
    assert edge.sum() > 10


@pytest.mark.parametrize("obliquity", [0.0, 60.0, 89.0])
def test_a_constant_texture_gives_coverage_times_colour_plus_background(obliquity):
    """Whatever the pieces (a 3 x 3 quad mesh: internal edges in many pixels; at 89 degrees the
    plane's far edge inside the frame), a constant texture shows cov x c + (1 - cov) x background,
    and every pixel is fully covered where the plane fills the view."""
    cam = Camera(width=16, height=16, fov_y=60)
    mesh = checker_plane(cam, size=400.0, repeats=50.0, distance=2.0, obliquity=obliquity, subdivisions=3)
    img, stats, f = _ref(cam, [mesh], [_constant(0.625)])
    cov = stats["coverage"][..., None]
    np.testing.assert_allclose(img, cov * 0.625 + (1 - cov) * np.array(BG), atol=1e-12)
    assert np.all((cov >= 0) & (cov <= 1)) and stats["fallbacks"] == 0
    if obliquity == 0:
        np.testing.assert_allclose(stats["coverage"], 1.0, atol=1e-12)
    else:  # the plane's far edge (200 sin(obliquity) away) crosses the top rows
        assert 0 < stats["edge_pixels"] <= 16 * 3 and np.all(stats["coverage"][f.mask][-16 * 8:] == 1.0)


# ---------------------------------------------------------------------------------------------
# the fallbacks say how far off they may be, per pixel
# ---------------------------------------------------------------------------------------------


def test_stratified_error_stays_within_its_bound_on_every_pixel():
    """Sub-scanlines everywhere (``method="stratified"``, 4 and 16 per cell boundary): against the
    exact result, every pixel's error is within the bound it reports, and the bound shrinks about
    4x with 4x the sub-scanlines (it is h w (dc n_lines + 2 |c|max), h the spacing)."""
    cam, meshes, textures = _silhouette_scene()
    exact, _, _ = _ref(cam, meshes, textures)
    bounds = []
    for samples in (4, 16):
        img, stats, _ = _ref(cam, meshes, textures, samples=samples, method="stratified")
        err = np.abs(img - exact).max(axis=2)
        assert np.all(err <= stats["error_bound"] + 1e-12), (err - stats["error_bound"]).max()
        assert stats["fallbacks"] == np.count_nonzero(stats["coverage"]) and stats["max_error_bound"] > 0
        bounds.append(stats["error_bound"])
    covered = bounds[0] > 0
    assert np.all(bounds[1] <= bounds[0] + 1e-15)
    # mostly 4x smaller (K rounds to whole sub-scanlines, and a bound past dc x area is capped there)
    assert np.median(bounds[1][covered] / bounds[0][covered]) < 0.3


def test_pixels_past_the_cell_budget_fall_back_with_a_bound():
    """A plane seen at 89.9 degrees out to 1e5 repeats of a 64-check texture: pixels near its far
    edge touch more cells than `CELL_BUDGET`; they are integrated by sub-scanlines, and two runs
    at different densities differ by no more than the sum of their bounds."""
    from aliasing.reference import CELL_BUDGET, STRATIFIED

    cam = Camera(width=8, height=8, fov_y=60, near=0.1, far=1e6)
    mesh = checker_plane(cam, size=2e4, repeats=1e5, distance=1.0, obliquity=89.9)
    tex = checkerboard(64, 64)
    a, sa, _ = _ref(cam, [mesh], [tex], samples=1)
    b, sb, _ = _ref(cam, [mesh], [tex], samples=16)
    fell = sa["status"] == STRATIFIED
    assert fell.any() and CELL_BUDGET > 1000
    assert np.all(np.abs(a - b).max(axis=2) <= sa["error_bound"] + sb["error_bound"] + 1e-12)
    assert np.all(sa["error_bound"][~fell] == 0) and np.all(np.isfinite(a))
    # the bound is capped by the colour range (both results average the same colours)
    assert np.all(sa["error_bound"][fell] > 0) and sa["max_error_bound"] <= 1.0 + 1e-9


def test_a_pixel_with_too_many_pieces_is_point_sampled_and_says_so():
    """200 triangles (a 10 x 10 grid of quads at random depths) inside one pixel: more pieces than
    `MAX_PIECES`. That pixel falls back to 16 x 16 point samples, its bound is the colour range,
    and it holds; the pixels around stay exact."""
    from aliasing.reference import MAX_PIECES, SAMPLED

    rng = np.random.default_rng(3)
    cam = pixel_camera(6, 6)
    g = 3.05 + 0.09 * np.arange(11)
    quads = []
    for i in range(10):
        for j in range(10):
            quads.append(_quad(cam, [[g[i], g[j]], [g[i + 1], g[j]], [g[i + 1], g[j + 1]], [g[i], g[j + 1]]], rng.uniform(2, 8)))
    assert 2 * len(quads) > MAX_PIECES
    pos = np.concatenate([q.positions for q in quads])
    tris = np.concatenate([q.triangles + 4 * k for k, q in enumerate(quads)])
    uvs = np.concatenate([q.uv for q in quads])
    img, stats, _ = _ref(cam, [Mesh(pos, uvs, tris)], [_constant(0.8)])
    assert stats["status"][3, 3] == SAMPLED and stats["fallbacks"] == 1
    exact = 0.81 * 0.8 + 0.19 * np.array(BG)  # the quads cover [3.05, 3.95]^2 of the pixel
    assert np.abs(img[3, 3] - exact).max() <= stats["error_bound"][3, 3]
    assert stats["error_bound"][3, 3] == pytest.approx(0.8 - min(BG))


from hypothesis import given, settings, strategies as st  # noqa: E402


@settings(max_examples=30, deadline=None)
@given(obliquity=st.floats(0.0, 89.9), rotation=st.floats(-90.0, 90.0), distance=st.floats(0.5, 20.0), size=st.floats(0.05, 50.0),
       shift=st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)), subdivisions=st.integers(1, 3))
def test_any_plane_partitions_every_pixel(obliquity, rotation, distance, size, shift, subdivisions):
    """For any plane (in view or not, edge-on or not, sub-pixel or filling the frame), each pixel's
    coverage lies in [0, 1] and a constant texture shows exactly cov x c + (1 - cov) x background:
    the visible pieces and the background partition every pixel square."""
    cam = Camera(width=12, height=12, fov_y=60)
    mesh = checker_plane(cam, size=size, repeats=3.0, distance=distance, obliquity=obliquity, rotation=rotation,
                         subdivisions=subdivisions)
    mesh = Mesh(mesh.positions + np.array([shift[0], shift[1], 0.0]) * distance, mesh.uv, mesh.triangles)
    img, stats, f = _ref(cam, [mesh], [_constant(0.625)])
    cov = stats["coverage"]
    assert np.all((cov >= 0) & (cov <= 1)) and stats["fallbacks"] == 0
    np.testing.assert_allclose(img, cov[..., None] * 0.625 + (1 - cov[..., None]) * np.array(BG), atol=1e-12)
    # a pixel whose centre the rasterizer covers is at least partly covered
    assert np.all(cov[f.mask] > 0)
