"""The shipped examples: every scene file under studies/ renders, the README's pictures are of them,
and the teapot OBJ is what its generator makes from Newell's patch data."""

import importlib.util
import tomllib
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from aliasing.errors import SceneError
from aliasing.geometry import mappings
from aliasing.render import render
from aliasing.scene import load_scene, parse_scene
from aliasing.texture.io import read_image

ROOT = Path(__file__).resolve().parents[1]
STUDIES = ROOT / "studies"
MESHES = STUDIES / "meshes"
N = 8  # quads per patch side in the committed OBJ (its header says so)


def _scene_files():
    """Every TOML under studies/ that is a scene (has [[objects]]), not a study."""
    out = []
    for p in sorted(STUDIES.rglob("*.toml")):
        if "objects" in tomllib.loads(p.read_text(encoding="utf-8")):
            out.append(p)
    return out


SCENES = _scene_files()
#: the README's "Texture coordinates beyond planes" pictures, each rendered from the scene of its name
PICTURED = ("cube", "sphere", "teapot_cylinder", "teapot_sphere", "teapot_cube")


def _generator(path=MESHES / "make_teapot.py"):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_examples_are_all_found():
    names = {p.stem for p in SCENES}
    assert set(PICTURED) | {"oblique_plane", "cylinder"} <= names


@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
def test_every_shipped_scene_loads_and_renders_a_covered_finite_picture(path):
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    data.setdefault("camera", {})["resolution"] = [48, 48]
    scene = parse_scene(data, source=str(path), base=path.parent)
    frame = render(scene)
    img = np.asarray(frame.image, float)
    assert np.all(np.isfinite(img))
    assert frame.mask.mean() >= 0.05, "the camera must see the objects"
    # a checker on the surface: the light checks (>= 0.3 in linear light in both textures) and the
    # dark ones (<= 0.02) differ by far more than 0.1 wherever both are seen, even blurred by the filter
    covered = img[frame.mask]
    assert np.ptp(covered.mean(axis=-1)) > 0.1, "the covered pixels must not be one colour"


@pytest.mark.parametrize("name", PICTURED)
def test_the_readme_pictures_are_of_the_shipped_scenes(name):
    scene = load_scene(STUDIES / f"{name}.toml")
    arr, _ = read_image(ROOT / "docs" / "images" / f"{name}.png")
    assert arr.shape[:2] == (scene.camera.height, scene.camera.width)
    assert (ROOT / "docs" / "images" / f"{name}.png").stat().st_size < 150_000, "keep the README's pictures small"


def test_the_committed_teapot_is_what_the_generator_makes():
    gen = _generator()
    positions, triangles = gen.tessellate(N)
    mesh = mappings.load_mesh(MESHES / "teapot.obj")
    # the OBJ holds 6 decimals: positions agree to half a unit in the last place
    np.testing.assert_allclose(mesh.positions, positions, rtol=0, atol=5e-7)
    np.testing.assert_array_equal(mesh.triangles, triangles)
    assert np.all(mesh.uv == 0), "no vt: the scenes take coordinates from a proxy"


def test_the_committed_texture_is_what_its_generator_makes():
    from aliasing.texture.colour_space import encode

    made = _generator(STUDIES / "textures" / "make_uv_grid.py").uv_grid()
    stored, encoding = read_image(STUDIES / "textures" / "uv_grid.png")
    assert encoding == "srgb" and stored.shape == made.shape == (384, 512, 3)
    # 8-bit sRGB: the stored code is the nearest to the encoded value, within half a step (+ rounding)
    assert np.abs(stored - encode(made, "srgb")).max() <= 0.5 / 255 + 1e-6  # read_image keeps the file's encoding


def test_the_teapot_counts_bounds_and_open_edges_follow_from_the_patch_data():
    gen = _generator()
    patches, points = gen.read_patches()
    assert patches.shape == (32, 16) and points.shape == (306, 3)  # Newell's 32 patches, 306 points
    mesh = mappings.load_mesh(MESHES / "teapot.obj")
    p, t = mesh.positions, mesh.triangles
    # triangles: 2 N^2 per patch, less the N that collapse on each of the 8 patches with a pole
    # (4 round the lid's knob, 4 round the bottom's centre: a row of 4 equal control points)
    poles = sum(len(set(row)) == 1 for row in patches.reshape(32, 4, 4)[:, 0].tolist())
    assert poles == 8
    assert len(t) == 32 * 2 * N * N - poles * N
    # bounds: inside the control points' box (the convex-hull property), y up: touching it at the
    # knob's top and the bottom's centre (patch corners), and at the body's radius 2 (a patch corner
    # row at z = 0.9 of the data)
    ctrl = gen.to_y_up(points[np.unique(patches)])
    lo, hi = p.min(axis=0), p.max(axis=0)
    assert np.all(lo >= ctrl.min(axis=0) - 1e-6) and np.all(hi <= ctrl.max(axis=0) + 1e-6)
    np.testing.assert_allclose([lo[1], hi[1]], [-gen.HEIGHT / 2, gen.HEIGHT / 2], atol=1e-6)
    np.testing.assert_allclose([lo[2], hi[2]], [-2.0, 2.0], atol=1e-6)
    # edges: a manifold surface, open exactly along the patch edges no other patch shares (rows of
    # 4 control points at the same positions, either way round; poles excluded): each such edge of
    # the data is N edges of the mesh
    e = np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1)
    _, uses = np.unique(e, axis=0, return_counts=True)
    assert uses.max() == 2, "no edge is shared by three triangles"
    grid = patches.reshape(32, 4, 4)
    edges = [g for P in grid for g in (P[0], P[-1], P[:, 0], P[:, -1])]
    keys = [tuple(map(tuple, np.round(points[g], 9))) for g in edges]
    count = Counter(min(k, k[::-1]) for k in keys)
    open_edges = sum(1 for k in keys if count[min(k, k[::-1])] == 1 and len(set(k)) > 1)
    assert open_edges == 16  # the rim's inner edge and the lid's outer edge (4 + 4), the spout's and handle's ends (4 + 4)
    assert (uses == 1).sum() == open_edges * N


@pytest.mark.parametrize("proxy", mappings.PROXIES)
def test_the_teapot_scenes_give_every_vertex_coordinates_in_range(proxy):
    scene = load_scene(STUDIES / f"teapot_{proxy}.toml")
    assert [o.description["method"] for o in scene.objects] == list(mappings.PROXY_METHODS)
    for obj in scene.objects:
        uv = obj.mesh.uv
        assert np.all(np.isfinite(uv))
        if obj.description["method"] == "target_normal":
            continue  # normal lines cross anywhere (the spout's lip); finite is what is promised
        # the seams' copies take u + 1 (cylinder, sphere): u in [0, 3/2), v in [0, 1]; the cube's
        # corners carried onto their triangle's face stay within a triangle (< 0.05) of [0, 1]
        lo, hi = ((0.0, 0.0), (1.5, 1.0)) if proxy != "cube" else ((-0.05, -0.05), (1.05, 1.05))
        assert np.all(uv.min(axis=0) >= lo) and np.all(uv.max(axis=0) <= hi)
        # and no triangle crosses a seam: it spans a small part of the texture
        corners = uv[obj.mesh.triangles]
        assert np.ptp(corners, axis=1).max() < 0.15


def test_a_proxy_moves_with_its_translate():
    """Moving the target and the proxy by the same offset leaves every coordinate as it was."""
    mesh = mappings.load_mesh(MESHES / "teapot.obj")
    offset = np.array([0.5, -1.575, 0.25])
    moved = mesh.transformed(np.eye(3), offset)
    for proxy in mappings.PROXIES:
        a = mappings.proxy_uv(mesh, proxy, "centre", radius=2.0, height=3.15)
        b = mappings.proxy_uv(moved, proxy, "centre", radius=2.0, height=3.15, translate=offset)
        # corner by corner (a vertex on a cube's diagonal may change its own face with the rounding
        # of the offset, and so whether it is copied, but not its triangle's face); 1e-9: that rounding
        np.testing.assert_allclose(b.uv[b.triangles], a.uv[a.triangles], atol=1e-9)


def test_proxy_fields_without_a_proxy_are_refused():
    obj = {"type": "mesh", "positions": [[0, 0, 1], [1, 0, 1], [0, 1, 1]], "triangles": [[0, 1, 2]], "uvs": [[0, 0], [1, 0], [0, 1]]}
    with pytest.raises(SceneError, match=r"objects\[0\]\.proxy_translate needs a proxy"):
        parse_scene({"objects": [dict(obj, proxy_translate=[0, 1, 0])]})
    with pytest.raises(SceneError, match=r"objects\[0\]\.proxy_translate must be a list of 3 numbers"):
        parse_scene({"objects": [dict(obj, proxy="sphere", proxy_translate=[0, 1])]})
