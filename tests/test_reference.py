"""The ground-truth reference: exactness, convergence of its sampled form, and its own error."""

import numpy as np

from aliasing.camera import Camera
from aliasing.geometry import Mesh, checker_plane
from aliasing.raster import rasterize
from aliasing.reference import DEFAULT_SAMPLES, reference_error, reference_image
from aliasing.render import render
from aliasing.scene import load_scene
from aliasing.texture import Texture, checkerboard
from conftest import pixel_camera, screen_to_world

from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[1] / "studies" / "oblique_plane.toml"


def _example(size=256):
    import tomllib
    from aliasing.scene import parse_scene

    data = tomllib.loads(EXAMPLE.read_text())
    data["camera"]["resolution"] = [size, size]
    scene = parse_scene(data, base=EXAMPLE.parent)
    meshes = [o.mesh for o in scene.objects]
    textures = [scene.textures[o.texture] for o in scene.objects]
    frags = rasterize(meshes, scene.camera, jacobian=False, extras=False)
    return frags, meshes, scene.camera, textures


def test_fronto_parallel_checks_give_the_analytic_area_fractions():
    """Orthographic, one world unit per pixel, checks 2.5 pixels wide: each pixel's average is
    the area of the white part, known in closed form."""
    cam = pixel_camera(20, 20)
    # a plane covering the view, u = x / 20 (pixels), v = y / 20, texture of 8 x 8 checks:
    # a check is 20 / 8 = 2.5 pixels wide
    corners = np.array([[0.0, 0.0], [20.0, 0.0], [20.0, 20.0], [0.0, 20.0]])
    pos = screen_to_world(cam, corners[:, 0], corners[:, 1], np.ones(4))
    mesh = Mesh(pos, corners / 20.0, [[0, 1, 2], [0, 2, 3]])
    tex = checkerboard(64, 8)  # colours 0 (check (0,0)) and 1
    f = rasterize(mesh, cam)
    ref = reference_image(f, [mesh], cam, [tex], (0, 0, 0))[..., 0]

    def white_fraction_1d(a, b):  # fraction of [a, b] (pixels) in odd checks of width 2.5
        xs = np.linspace(a, b, 200001)
        return np.mean(np.floor(xs / 2.5) % 2)

    fx = np.array([white_fraction_1d(c, c + 1) for c in range(20)])
    # 2D: white where exactly one of the two axes is odd: f = fx (1 - fy) + (1 - fx) fy
    want = fx[None, :] * (1 - fx[:, None]) + (1 - fx[None, :]) * fx[:, None]
    np.testing.assert_allclose(ref, want, atol=2e-5)  # the 1D oracle's grid resolution


def test_reference_matches_brute_force_supersampling_on_an_oblique_plane():
    cam = Camera(width=24, height=24, fov_y=60)
    mesh = checker_plane(cam, size=4.0, repeats=2.0, distance=2.0, obliquity=70.0, rotation=23.0)
    tex = checkerboard(64, 8)
    f = rasterize(mesh, cam)
    stats = {}
    ref = reference_image(f, [mesh], cam, [tex], (0, 0, 0), stats=stats)
    from aliasing.raster.projective import projective_maps

    maps = projective_maps([mesh], cam)
    # pixels the plane covers entirely (the silhouette's are tested in test_reference_silhouettes.py)
    rows, cols = np.nonzero(f.mask & (stats["coverage"] == 1.0))
    rng = np.random.default_rng(0)
    pick = rng.choice(len(rows), 30, replace=False)
    k = 400  # k x k stratified point samples: error <= (cell edges crossing a pixel) / k
    g = (np.arange(k) + 0.5) / k
    for p in pick:
        r, c = rows[p], cols[p]
        m = maps[f.triangle_id[r, c]]
        xs, ys = np.meshgrid(c + g, r + g)
        w = m[2, 0] * xs + m[2, 1] * ys + m[2, 2]
        u = (m[0, 0] * xs + m[0, 1] * ys + m[0, 2]) / w
        v = (m[1, 0] * xs + m[1, 1] * ys + m[1, 2]) / w
        brute = np.mean((np.floor(u * 8) + np.floor(v * 8)) % 2)
        assert abs(ref[r, c, 0] - brute) < 0.02


def test_sampled_reference_converges_quadrupling_samples_at_least_halves_the_error():
    frags, meshes, cam, textures = _example(128)
    exact = reference_image(frags, meshes, cam, textures, (0, 0, 0))
    m = frags.mask
    errs = []
    for s in (2, 8, 32):
        a = reference_image(frags, meshes, cam, textures, (0, 0, 0), samples=s, method="stratified")
        errs.append(np.sqrt(np.mean((a[m] - exact[m]) ** 2)))
    assert errs[1] <= 0.5 * errs[0] and errs[2] <= 0.5 * errs[1], errs


def test_default_reference_within_1e_3_rms_of_a_much_denser_run():
    frags, meshes, cam, textures = _example(128)
    err = reference_error(frags, meshes, cam, textures, samples=DEFAULT_SAMPLES, dense=1024)
    # the exact path has no sampling error; the dense run's own error (~1e-4 at 1024) dominates
    assert err < 1e-3, err
    dense = reference_image(frags, meshes, cam, textures, (0, 0, 0), samples=1024, method="stratified")
    exact = reference_image(frags, meshes, cam, textures, (0, 0, 0))
    assert np.sqrt(np.mean((dense[frags.mask] - exact[frags.mask]) ** 2)) < 1e-3


def test_constant_texture_reference_is_constant_and_finite_at_grazing_angles():
    for obliquity in (0.0, 89.0, 89.99):
        cam = Camera(width=32, height=32, fov_y=60)
        mesh = checker_plane(cam, size=100.0, repeats=50.0, distance=2.0, obliquity=obliquity)
        f = rasterize(mesh, cam)
        tex = Texture(np.full((4, 4, 3), 0.625))
        stats = {}
        ref = reference_image(f, [mesh], cam, [tex], (0, 0, 0), stats=stats)
        # the plane's colour over the part of each pixel it covers, black over the rest (at
        # 89.99 degrees the plane is a sliver: its pixels are partly covered)
        np.testing.assert_allclose(ref, np.repeat(0.625 * stats["coverage"][..., None], 3, axis=2), atol=1e-12)
        assert stats["coverage"][f.mask].min() > 0
        chk = reference_image(f, [mesh], cam, [checkerboard(64, 8)], (0, 0, 0))
        assert np.all(np.isfinite(chk)) and chk[f.mask].min() >= 0 and chk[f.mask].max() <= 1


def test_render_reference_through_the_scene_api(tmp_path):
    scene = load_scene(EXAMPLE)
    frame = render(scene, filter_name="reference")
    assert frame.filter == "reference" and np.all(np.isfinite(frame.image))
    # far away the footprint covers many checks: the average tends to the checker mean 0.5
    rows = np.nonzero(frame.mask.any(axis=1))[0]
    assert abs(frame.image[rows[0] : rows[0] + 3][frame.mask[rows[0] : rows[0] + 3]].mean() - 0.5) < 0.05
