"""The alignment check's absolute ceiling and its refusals (issue 36, `aliasing.alignment`): a
frame of another scene, a black, transposed, 0..255 or non-finite frame is refused by name before
any metric, while every frame of the right scene, by each of our filters and each peer that is
installed, still passes."""

from __future__ import annotations

import numpy as np
import pytest

from aliasing.alignment import CEILING_FACTOR, FLOOR, _blur, _erode, ceiling, diagnose
from aliasing.cli import main
from aliasing.errors import AlignmentError
from aliasing.filters import filter_names
from aliasing.interchange import score_frame
from aliasing.render import bracket_frames, own_bilinear, render, scene_contrast
from aliasing.scene import parse_scene
from aliasing.texture import Texture, write_image
from aliasing.texture.colour_space import encode
from peer_scenes import asymmetric_scene


def _data(**obj):
    d = {"camera": {"resolution": [48, 48]}, "textures": {"t": {"kind": "checker", "size": 64, "checks": 8}},
         "objects": [{"type": "checker_plane", "texture": "t", "obliquity": 60, "repeats": 4, "distance": 4, "size": 40}]}
    d["objects"][0].update(obj)
    return d


def _scene(**obj):
    return parse_scene(_data(**obj))


@pytest.fixture(scope="module")
def scene():
    return _scene()


@pytest.fixture(scope="module")
def good(scene):
    return render(scene, filter_name="trilinear").image


def _refused(scene, frame, *words, check=True):
    with pytest.raises(AlignmentError) as e:
        score_frame(scene, frame, check=check, metrics=["rmse"])
    msg = str(e.value)
    assert "\n" not in msg, msg
    for w in words:
        assert w in msg, (w, msg)
    return msg


@pytest.mark.parametrize("other", [dict(obliquity=80), dict(obliquity=40), dict(rotation=40), dict(distance=6)])
def test_a_frame_of_another_scene_is_refused(scene, other):
    frame = render(_scene(**other), filter_name="trilinear").image
    _refused(scene, frame, "matches no frame of this scene", "another scene")


def test_a_frame_of_another_fov_is_refused(scene):
    d = _data()
    d["camera"]["fov_y"] = 40
    _refused(scene, render(parse_scene(d), filter_name="trilinear").image, "another scene")


def test_a_transposed_square_frame_is_named(scene, good):
    _refused(scene, good.transpose(1, 0, 2), "looks transposed", "H rows of W pixels")


def test_a_frame_of_8_bit_code_values_is_named(scene, good):
    _refused(scene, np.round(good * 255), "looks 8-bit values (0..255)", "divide by 255")
    _refused(scene, np.round(encode(good, "srgb") * 255), "looks 8-bit sRGB values (0..255)", "decode sRGB")


def test_a_black_frame_is_named_constant(scene, good):
    _refused(scene, np.zeros_like(good), "one constant colour (0.0, 0.0, 0.0)", "drew no texture")


@pytest.mark.parametrize("check", [True, False])
def test_non_finite_pixels_are_refused_before_any_metric_naming_how_many(scene, good, check):
    one = good.copy()
    one[5, 7, 1] = np.nan
    _refused(scene, one, "holds NaN or inf in 1 of its 2304 pixels (the first at column 7, row 5)", check=check)
    inf = good.copy()
    inf[:2] = np.inf
    _refused(scene, inf, "in 96 of its 2304 pixels", check=check)
    _refused(scene, np.full_like(good, np.nan), "in 2304 of its 2304 pixels", check=check)  # was: FLIP 0.968


def test_every_frame_of_the_scene_by_our_filters_passes(scene):
    for name in [*filter_names(), "reference"]:
        sc = score_frame(scene, render(scene, filter_name=name).image, metrics=["rmse"])
        assert sc.alignment.aligned, (name, sc.alignment.message)


PEERS = [("gl", ["gl:nearest", "gl:linear", "gl:trilinear", "gl:aniso16"]),
         ("OpenImageIO", ["oiio:nomip", "oiio:trilinear", "oiio:aniso", "oiio:trilinear-bicubic"]),
         ("mitsuba", ["mitsuba:spp1", "mitsuba:spp16"])]


@pytest.mark.parametrize("module, methods", PEERS)
@pytest.mark.parametrize("obliquity, texture", [(60, "checker"), (85, "text")])
def test_every_peer_frame_of_the_scene_passes(module, methods, obliquity, texture):
    """The ceiling must not refuse a right frame: real renderers, at a moderate and a grazing angle
    (text at 85 degrees gave the largest peer difference measured, gl:aniso4 at 1.8x the bracket)."""
    pytest.importorskip("moderngl" if module == "gl" else module)
    d = _data(obliquity=obliquity, repeats=40 if obliquity > 80 else 4)
    if texture != "checker":
        d["textures"]["t"] = {"kind": "skimage", "image": texture}
    s = parse_scene(d)
    frags = render(s, filter_name="bilinear", diagnostics=True).fragments
    for name in methods:
        f = render(s, filter_name=name, fragments=frags)
        assert f.alignment.aligned, (name, f.alignment.message)


def test_the_ceiling_follows_its_derivation(scene, good):
    """ceiling = CEILING_FACTOR x the larger bracket's difference + FLOOR + contrast / 255, the
    differences after the blur over the compared pixels; a frame just past it is refused, one
    just within it passes."""
    frags = render(scene, filter_name="bilinear", diagnostics=True).fragments
    ours = own_bilinear(scene, frags)
    inner = _erode(frags.mask, 2)
    d = {k: float(np.mean(np.abs(_blur(v) - _blur(ours))[inner])) for k, v in bracket_frames(scene, frags).items()}
    top = ceiling(d, scene_contrast(scene))
    assert top == pytest.approx(CEILING_FACTOR * max(d.values()) + FLOOR + 1.0 / 255)  # the checker: 0 and 1
    assert scene_contrast(scene) == 1.0
    # a constant texture: both brackets are 0, so a frame off by more than FLOOR + rounding is refused
    flat = _scene()
    flat = type(flat)(flat.camera, {"t": Texture(np.full((8, 8, 3), 0.4))}, flat.objects, flat.render)
    right = render(flat, filter_name="trilinear").image
    assert score_frame(flat, right, metrics=["rmse"]).alignment.aligned
    off = right.copy()
    off[frags.mask] += 0.5 * FLOOR
    assert score_frame(flat, off, metrics=["rmse"]).alignment.aligned
    off[frags.mask] += 2 * FLOOR
    _refused(flat, off, "above the 0.0020 any frame of this scene can have")
    # without brackets, the contrast itself (no two frames within the texels' range differ more)
    assert ceiling({}, 1.0) == 1.0 + FLOOR and ceiling({}, None) == np.inf
    assert diagnose(good, ours, frags.mask, contrast=1.0).aligned
    assert diagnose(good * 255, ours, frags.mask, contrast=1.0).verdict == "8-bit values (0..255)"
    assert diagnose(np.zeros_like(good), ours, frags.mask, contrast=0.2).verdict == "constant"


def test_a_texture_gl_cannot_hold_renders_black_and_is_refused():
    """GL's largest texture (16384 on llvmpipe) is smaller than ours (32768): a 20000-wide texture
    was drawn black and called "aligned (mean difference 0.5000)"."""
    pytest.importorskip("moderngl")
    j, i = np.mgrid[0:2, 0:20000]
    tex = Texture((((i // 500) + j) % 2).astype(np.float32), wrap="repeat")
    s = asymmetric_scene(48, 32, texture=tex, uv1=(1.0, 1.0))
    with pytest.raises(AlignmentError, match=r"the gl:linear frame does not line up with the scene: it is one constant colour \(0.0, 0.0, 0.0\)"):
        render(s, filter_name="gl:linear")


def test_score_cli_refuses_by_name_and_no_check_never_scores_another_size(tmp_path, capsys, scene, good):
    p = tmp_path / "scene.toml"
    from test_interchange import _toml

    p.write_text(_toml(_data()))
    ok = write_image(tmp_path / "ok.exr", good)
    assert main(["score", str(p), str(ok)]) == 0, capsys.readouterr().err
    capsys.readouterr()
    other = write_image(tmp_path / "other.exr", render(_scene(obliquity=80), filter_name="trilinear").image)
    assert main(["score", str(p), str(other)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "matches no frame of this scene" in err, err
    # --no-check scores a misaligned frame (the verdict printed) but never one of another size
    assert main(["score", str(p), str(other), "--no-check"]) == 0
    assert "matches no frame" in capsys.readouterr().err
    small = write_image(tmp_path / "small.exr", good[:40])
    assert main(["score", str(p), str(small), "--no-check"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "cannot be scored" in err and "48x40 but the scene's camera renders 48x48" in err, err
    nan = good.copy()
    nan[3, 3] = np.nan
    oiio = pytest.importorskip("OpenImageIO")  # (our writer refuses NaN: a renderer's own EXR writer does not)
    bad = tmp_path / "nan.exr"
    assert oiio.ImageBuf(nan.astype(np.float32)).write(str(bad))
    assert main(["score", str(p), str(bad), "--no-check", "--json", str(tmp_path / "s.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "NaN or inf in 1 of its 2304 pixels" in err, err
    assert not (tmp_path / "s.json").exists()  # refused before any metric: nothing written
