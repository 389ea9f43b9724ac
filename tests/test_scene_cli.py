import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aliasing.cli import main
from aliasing.errors import SceneError
from aliasing.render import render
from aliasing.scene import load_scene, parse_scene
from aliasing.texture import read_image, write_image

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "studies" / "oblique_plane.toml"


def test_example_scene_renders_what_was_looked_at(tmp_path):
    """The README's picture (docs/images, checked by eye when committed) is what the example
    scene renders: same 8-bit values, up to one code value on a handful of pixels for
    floating-point differences between machines."""
    out = tmp_path / "example.png"
    assert main(["render", str(EXAMPLE), "-o", str(out)]) == 0
    got, _ = read_image(out)
    want, _ = read_image(ROOT / "docs" / "images" / "oblique_plane_bilinear.png")
    diff = np.abs(got - want) * 255
    assert diff.max() <= 1.0 + 1e-3 and np.mean(diff > 0) < 1e-3


def test_example_scene_content():
    scene = load_scene(EXAMPLE)
    frame = render(scene)
    img = frame.image
    # above the horizon: the background; near the bottom: resolvable checks, black and white
    np.testing.assert_allclose(img[:100], 0.18)
    bottom = img[-60:, :, 0]
    assert np.mean((bottom < 0.02) | (bottom > 0.98)) > 0.8  # checks resolved: mostly pure black or white
    assert 0.4 < bottom.mean() < 0.6
    assert np.all(np.isfinite(img))
    # point sampling returns texels only; bilinear stays within the texels' range
    point = render(scene, filter_name="point")
    assert set(np.unique(point.image[point.mask])) == {0.0, 1.0}
    assert img[frame.mask].min() >= 0.0 and img[frame.mask].max() <= 1.0


def test_cli_render_formats_and_overrides(tmp_path, capsys):
    for ext in (".png", ".exr", ".tif"):
        out = tmp_path / f"o{ext}"
        assert main(["render", str(EXAMPLE), "-o", str(out), "--filter", "point", "--interp", "affine"]) == 0
        assert out.stat().st_size > 0
    err = capsys.readouterr().err
    assert "filter point" in err and "raster" in err


def test_cli_render_of_the_reference_says_how_exact_it_is(tmp_path, capsys, monkeypatch):
    """A reference frame reports its exactness: every pixel exact here (the example has
    silhouettes: its partly covered pixels are counted), or the fallback pixels and their bound."""
    assert main(["render", str(EXAMPLE), "-o", str(tmp_path / "r.png"), "--filter", "reference"]) == 0
    err = capsys.readouterr().err
    assert "reference: exact on every pixel (" in err and "partly covered)" in err
    import aliasing.render as R

    real = R.render

    def with_fallback(*a, **k):
        frame = real(*a, **k)
        frame.counters.update(reference_fallback_pixels=3, reference_error_bound=0.25)
        return frame

    monkeypatch.setattr(R, "render", with_fallback)  # the CLI imports render when it runs
    assert main(["render", str(EXAMPLE), "-o", str(tmp_path / "r2.png"), "--filter", "reference"]) == 0
    assert "reference: 3 pixels by a fallback, largest per-pixel error bound 0.25" in capsys.readouterr().err


@pytest.mark.parametrize(
    "args, message",
    [
        (["--filter", "bilnear"], "did you mean 'bilinear'"),
        (["--interp", "perspektive"], "did you mean 'perspective'"),
        (["-o", "out.jpgx"], "--output must end in"),
    ],
)
def test_cli_bad_arguments_exit_2_with_a_message(tmp_path, capsys, args, message):
    argv = ["render", str(EXAMPLE), "-o", str(tmp_path / "o.png")] + args
    if "-o" in args:
        argv = ["render", str(EXAMPLE)] + args
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_python_dash_m_works(tmp_path):
    out = tmp_path / "m.png"
    r = subprocess.run([sys.executable, "-m", "aliasing", "render", str(EXAMPLE), "-o", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert out.exists() and "rendered" in r.stderr and r.stdout == ""


BASE = """
[camera]
fov_y = 60
resolution = [32, 24]
[textures.c]
kind = "checker"
size = 16
checks = 4
[[objects]]
type = "checker_plane"
distance = 3
obliquity = 40
"""


def _load(tmp_path, text):
    p = tmp_path / "s.toml"
    p.write_text(text)
    return load_scene(p)


@pytest.mark.parametrize(
    "old, new, message",
    [
        ("fov_y = 60", "fov_y = 200", r"camera.fov_y must be < 180"),
        ("fov_y = 60", "fov_y = 0", r"camera.fov_y must be > 0"),
        ("fov_y = 60", "fov = 60", r"camera.fov is not a known key \(did you mean 'fov_y'\?\)"),
        ("fov_y = 60", "fov_y = 60\nnear = 0", r"camera.near must be > 0"),
        ("fov_y = 60", "fov_y = 60\nnear = 2\nfar = 1", r"camera.far must be greater than camera.near"),
        ("resolution = [32, 24]", "resolution = [-32, 24]", r"camera.resolution must be between 1 and 16384"),
        ("resolution = [32, 24]", "resolution = [100000, 100000]", r"camera.resolution must be between 1 and 16384"),
        ("distance = 3", "distance = \"far\"", r"objects\[0\].distance must be a number"),
        ("obliquity = 40", "obliquity = 95", r"objects\[0\].obliquity must be <= 90"),
        ("obliquity = 40", "obliquty = 40", r"did you mean 'obliquity'"),
        ("type = \"checker_plane\"", "type = \"checkerplane\"", r"objects\[0\].type must be one of .* \(did you mean 'checker_plane'\?\)"),
        ("checks = 4", "checks = 0", r"textures.c.checks must be a positive whole number"),
        ("kind = \"checker\"\nsize = 16\nchecks = 4", "kind = \"file\"\npath = \"missing.png\"", r"textures.c is invalid: texture file .*missing.png.* does not exist"),
        ("obliquity = 40", "obliquity = 40\n[render]\nfilter = \"bilinaer\"", r"render.filter must be one of .*did you mean 'bilinear'"),
        ("fov_y = 60", "fov_y = [60", r"malformed TOML"),
    ],
)
def test_scene_errors_name_the_field(tmp_path, old, new, message):
    assert old in BASE
    with pytest.raises(SceneError, match=message):
        _load(tmp_path, BASE.replace(old, new, 1))


def test_inline_mesh_grid_and_file_texture(tmp_path):
    write_image(tmp_path / "tex.png", np.full((4, 4, 3), 0.5))
    text = """
[camera]
resolution = [16, 16]
fov_y = 90
[textures.img]
kind = "file"
path = "tex.png"
wrap = "clamp"
[[objects]]
type = "mesh"
positions = [[-1, -1, 2], [1, -1, 2], [0, 1, 2]]
uvs = [[0, 0], [1, 0], [0.5, 1]]
triangles = [[0, 1, 2]]
[[objects]]
type = "grid"
subdivisions = 3
translate = [0, 0, 5]
width = 4
height = 4
[render]
filter = "point"
background = [1, 0, 0]
"""
    scene = _load(tmp_path, text)
    assert scene.textures["img"].encoding == "srgb"
    frame = render(scene)
    img = frame.image
    covered = img[frame.mask]
    np.testing.assert_allclose(covered, scene.textures["img"].linear[0, 0, 0], rtol=1e-6)
    np.testing.assert_array_equal(img[~frame.mask], np.broadcast_to([1.0, 0, 0], img[~frame.mask].shape))
    assert set(np.unique(frame.fragments.object_id)) == {-1, 0, 1}


def test_inline_mesh_errors(tmp_path):
    base = "[[objects]]\ntype = \"mesh\"\npositions = [[0,0,1],[1,0,1],[0,1,1]]\nuvs = [[0,0],[1,0],[0,1]]\ntriangles = [[0,1,3]]\n"
    with pytest.raises(SceneError, match=r"objects\[0\] is invalid: mesh.triangles index vertices 0..2"):
        _load(tmp_path, base)
    with pytest.raises(SceneError, match=r"objects\[0\].positions must be a list of rows of 3 numbers"):
        _load(tmp_path, base.replace("[0,0,1],[1,0,1]", "[0,0],[1,0,1]"))
    with pytest.raises(SceneError, match=r"objects\[0\].positions must hold finite numbers"):
        _load(tmp_path, base.replace("[0,0,1],[1,0,1]", "[0,nan,1],[1,0,1]"))


def test_parse_scene_requires_objects():
    with pytest.raises(SceneError, match="objects is required"):
        parse_scene({"camera": {}})


@pytest.mark.parametrize("wrap", ["repeat", "mirror", "clamp", "border"])
@pytest.mark.parametrize("filter_name", ["point", "bilinear"])
def test_constant_texture_renders_constant(tmp_path, wrap, filter_name):
    """An oblique plane with a constant texture is that constant in every covered pixel, to one
    float64 ulp (the bilinear weights sum to 1), whatever the wrap mode (border colour equal)."""
    c = 0.375
    write_image(tmp_path / "c.exr", np.full((8, 12, 3), c))
    text = f"""
[camera]
resolution = [64, 48]
[textures.t]
kind = "file"
path = "c.exr"
wrap = "{wrap}"
border = [{c}, {c}, {c}]
[[objects]]
type = "checker_plane"
size = 30
repeats = 7.3
distance = 3
obliquity = 80
rotation = 17
[render]
filter = "{filter_name}"
"""
    frame = render(_load(tmp_path, text))
    assert frame.mask.sum() > 500
    np.testing.assert_allclose(frame.image[frame.mask], c, rtol=0, atol=np.spacing(c))


def test_render_suggests_the_reference_too(capsys):
    assert main(["render", str(ROOT / "studies" / "oblique_plane.toml"), "--filter", "referense", "-o", "x.png"]) == 2
    assert "did you mean 'reference'" in capsys.readouterr().err


def test_a_reader_that_stops_early_is_not_an_error(monkeypatch, capsys):
    # `aliasing plan SCENE | head -1`: the pipe is closed while the plan is printed
    class ClosedPipe:
        def write(self, text):
            raise BrokenPipeError(32, "Broken pipe")

        def flush(self):
            raise BrokenPipeError(32, "Broken pipe")

        def fileno(self):
            raise ValueError("no file descriptor")

    monkeypatch.setattr(sys, "stdout", ClosedPipe())
    assert main(["plan", str(ROOT / "studies" / "oblique_plane.toml")]) == 0
    assert "error" not in capsys.readouterr().err
