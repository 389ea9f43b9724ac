"""Real textures: scikit-image's bundled photographs, user image files, their cells and the
under-sampled pixels, in scene files and studies."""

from pathlib import Path

import numpy as np
import pytest

from aliasing.camera import Camera
from aliasing.errors import SceneError, StudyError, TextureError
from aliasing.geometry import checker_plane
from aliasing.metrics import undersampled_mask
from aliasing.raster import rasterize
from aliasing.reference import reference_image
from aliasing.scene import parse_scene
from aliasing.study.cells import cell_key
from aliasing.study.runner import run_study
from aliasing.study.spec import parse_study
from aliasing.texture import BUNDLED_IMAGES, Texture, bundled_image, checkerboard, write_image

ROOT = Path(__file__).resolve().parents[1]


def test_the_bundled_images_load_offline_as_stored():
    """scikit-image ships the five photographs in its package (no download): shapes as its
    documentation gives them, sRGB by default, 8-bit values scaled to [0, 1]."""
    import skimage.data

    shapes = {"brick": (512, 512, 1), "grass": (512, 512, 1), "gravel": (512, 512, 1), "text": (172, 448, 1), "astronaut": (512, 512, 3)}
    assert set(shapes) == set(BUNDLED_IMAGES)
    for name, shape in shapes.items():
        t = bundled_image(name)
        assert (t.height, t.width, t.channels) == shape and t.encoding == "srgb"
        raw = getattr(skimage.data, name)()
        assert np.array_equal(t.data.reshape(raw.shape), raw / 255.0)
    lin = bundled_image("brick", encoding="linear")
    assert np.array_equal(lin.linear, lin.data.astype(np.float32))
    assert bundled_image("brick").linear.mean() < lin.linear.mean()  # decoding sRGB darkens the mid-tones
    with pytest.raises(TextureError, match="unknown bundled image 'bricks'.*brick"):
        bundled_image("bricks")


def test_cells_are_checks_for_the_checker_and_texels_for_an_image():
    assert checkerboard(64, (8, 4)).cell_counts == (8, 4)
    text = bundled_image("text")
    assert text.cell_counts == (448, 172) and text.cells().shape[:2] == (172, 448)


def test_under_sampled_means_a_texel_narrower_than_a_pixel_along_a_screen_axis():
    """One definition for checkers and images (aliasing.metrics.check_width_px): on a facing plane
    a texel is W r d / (s h) texels per pixel along u (r repeats over side s, distance d, focal
    length h pixels) and H r d / (s h) along v; the non-square text image (448 x 172) is
    under-sampled where u's texels are narrower than a pixel though v's are wider. A 45-degree
    rotation divides each entry of J by sqrt 2: s texels per pixel then under-samples only
    beyond s = sqrt 2 (the square pixel lattice's Nyquist limit along x and y)."""
    cam = Camera(width=24, height=24, fov_y=60)
    tex = bundled_image("text")
    for per_px_u, want in ((1.25, True), (0.8, False)):
        d = per_px_u * 10.0 * cam.focal_px / (tex.width * 1.0)  # size 10, repeats 1
        f = rasterize(checker_plane(cam, size=10.0, repeats=1.0, distance=d, obliquity=0.0), cam)
        j = f.texel_jacobian(tex.width, tex.height)
        assert np.allclose(np.abs(j[:, 0, 0]), per_px_u) and np.allclose(np.abs(j[:, 1, 1]), per_px_u * 172 / 448)
        under = undersampled_mask(f.duv, tex.cell_counts, f.mask)
        assert f.mask.any() and np.all(under[f.mask] == want)
    c, s = np.cos(np.pi / 4), np.sin(np.pi / 4)
    for scale, want in ((1.3, False), (1.5, True)):
        duv = np.broadcast_to(scale / 64 * np.array([[c, -s], [s, c]]), (3, 3, 2, 2))
        assert np.all(undersampled_mask(duv, (64, 64), np.ones((3, 3), bool)) == want)


def test_the_reference_of_an_image_is_the_average_of_the_texels_a_pixel_covers():
    """A facing plane filling an 8 x 8 frame with a random 16 x 16 texture: every pixel covers
    exactly 2 x 2 texels, so the exact reference is their linear-light mean (float64 rounding of
    the projective map: 1e-9)."""
    rng = np.random.default_rng(6)
    tex = Texture(rng.uniform(0, 1, (16, 16, 3)), encoding="srgb")
    cam = Camera(width=8, height=8, fov_y=60)
    mesh = checker_plane(cam, size=8 * 3.0 / cam.focal_px, repeats=1.0, distance=3.0, obliquity=0.0)
    f = rasterize(mesh, cam)
    assert f.mask.all()
    ref = reference_image(f, [mesh], cam, [tex], (0, 0, 0))
    want = tex.linear.astype(np.float64).reshape(8, 2, 8, 2, 3).mean(axis=(1, 3))
    assert np.allclose(ref, want, atol=1e-9, rtol=0)


def test_scene_files_take_bundled_and_file_textures(tmp_path):
    base = {"camera": {"resolution": [16, 16]}, "objects": [{"type": "checker_plane", "distance": 3.0}]}
    s = parse_scene({**base, "textures": {"t": {"kind": "skimage", "image": "gravel", "encoding": "linear"}}})
    assert s.textures["t"].encoding == "linear" and s.textures["t"].width == 512
    with pytest.raises(SceneError, match=r"textures.t.image must be one of brick.*got 'gravle'.*gravel"):
        parse_scene({**base, "textures": {"t": {"kind": "skimage", "image": "gravle"}}})
    with pytest.raises(SceneError, match=r"textures.t.image is required"):
        parse_scene({**base, "textures": {"t": {"kind": "skimage"}}})
    write_image(tmp_path / "mine.png", np.full((4, 6, 3), 0.5))
    s = parse_scene({**base, "textures": {"t": {"kind": "file", "path": "mine.png"}}}, base=tmp_path)
    assert (s.textures["t"].width, s.textures["t"].height, s.textures["t"].encoding) == (6, 4, "srgb")


def _study(tmp_path=None, **extra):
    data = {"axes": {"distance": [3.0], "obliquity": [0.0, 70.0], "texture_size": [32, 64], "checks": [4, 8], "resolution": [16],
                     "texture": ["checker", "text", "astronaut"]},
            "filters": [{"name": "trilinear"}, {"name": "reference"}],
            "metrics": {"compute": ["aliasing_error", "rmse", "ssim", "flip"], "repeats": 1, "pixel_sets": ["edges", "all"]}}
    for k, v in extra.items():
        data[k] = {**data.get(k, {}), **v}
    return parse_study(data, name="tex", base=tmp_path or ".")


def test_fixed_textures_do_not_cross_the_checker_axes_and_unknown_names_are_refused(tmp_path):
    st = _study()
    sc = st.scenarios()
    assert len(sc) == st.n_scenarios == 2 * (2 * 2 + 2)
    images = [s for s in sc if s["texture"] != "checker"]
    assert len(images) == 4 and all(s["texture_size"] == 0 and s["checks"] == 0 for s in images)
    assert st.pixel_sets == ("interior", "edges", "all")
    with pytest.raises(StudyError, match=r"axes.texture names no texture: 'brik'.*brick"):
        _study(axes={"texture": ["brik"]})
    with pytest.raises(StudyError, match=r"metrics.pixel_sets names an unknown pixel set 'edge'.*edges"):
        _study(metrics={"pixel_sets": ["edge"]})
    with pytest.raises(StudyError, match=r"textures.checker is the axes' own checkerboard"):
        _study(textures={"checker": {"kind": "skimage", "image": "brick"}})
    with pytest.raises(StudyError, match=r"textures.mine is invalid: texture file .*missing.png. does not exist"):
        _study(tmp_path, textures={"mine": {"kind": "file", "path": "missing.png"}})


def test_a_study_over_images_and_a_user_file(tmp_path):
    """Image textures through the whole study: rows name the texture, its size and encoding, the
    reference scores 0 against itself in every pixel set (FLIP included), and a changed file is a
    changed cell."""
    write_image(tmp_path / "mine.png", np.linspace(0, 1, 5 * 7 * 3).reshape(5, 7, 3))
    st = _study(tmp_path, axes={"texture": ["text", "astronaut", "mine"], "texture_size": [32], "checks": [4], "obliquity": [70.0]},
                textures={"mine": {"kind": "file", "path": "mine.png", "encoding": "linear"}})
    df = run_study(st, tmp_path / "out", workers=1, progress=False).set_index(["texture", "filter"])
    assert len(df) == 6
    assert tuple(df.loc[("text", "trilinear"), ["texture_width", "texture_height", "encoding"]]) == (448, 172, "srgb")
    assert tuple(df.loc[("mine", "trilinear"), ["texture_width", "texture_height", "encoding"]]) == (7, 5, "linear")
    for col in ("rmse", "rmse_edges", "rmse_all", "flip", "flip_edges", "flip_all"):
        assert np.all(df.xs("reference", level="filter")[col] == 0.0), col
        assert np.all(df.xs("trilinear", level="filter")[col] > 0.0), col
    tri = df.xs("trilinear", level="filter")
    assert np.all(tri["pixels"] + tri["pixels_edges"] == tri["pixels_all"]) and np.all(tri["pixel_set"] == "interior")
    scenario = next(s for s in st.scenarios() if s["texture"] == "mine")
    before = cell_key(st, scenario, st.filters[0])
    write_image(tmp_path / "mine.png", np.zeros((5, 7, 3)))
    again = _study(tmp_path, axes={"texture": ["text", "astronaut", "mine"], "texture_size": [32], "checks": [4], "obliquity": [70.0]},
                   textures={"mine": {"kind": "file", "path": "mine.png", "encoding": "linear"}})
    assert cell_key(again, scenario, again.filters[0]) != before


def test_the_shipped_textures_study_parses():
    from aliasing.study.spec import load_study

    st = load_study(ROOT / "studies" / "textures.toml")
    assert set(BUNDLED_IMAGES) <= set(st.axes["texture"]) and st.n_scenarios == len(st.scenarios())
    assert {"flip", "aliasing_error"} <= set(st.metrics) and "edges" in st.pixel_sets
