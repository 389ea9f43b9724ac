"""Numeric edge cases and careless API use (issue 36): SSIM of tiny frames, Jacobians past 1e19
texels per pixel at the public filters, fragments of another scene, textures written behind the
toolkit's back, superscript digits in peer names."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from skimage.metrics import structural_similarity

from aliasing.cli import main
from aliasing.errors import FilterError
from aliasing.filters import FilterOptions, filter_names, get_filter
from aliasing.filters._common import MAX_FOOTPRINT
from aliasing.methods import check_method
from aliasing.metrics import _ssim_window, luminance, ssim
from aliasing.render import render
from aliasing.scene import parse_scene
from aliasing.texture import Texture

SCENE = {"camera": {"resolution": [16, 16]}, "textures": {"t": {"kind": "checker", "size": 8, "checks": 2}},
         "objects": [{"type": "checker_plane", "texture": "t", "obliquity": 60, "repeats": 4, "size": 40}]}


# -- SSIM of frames under 3 pixels a side -----------------------------------------------------------

def test_ssim_of_a_tiny_frame_is_the_one_window_formula():
    """Was: 1 only when bit-identical, else 0 (a 1 x 1 frame equal to 2.4e-15 scored 0)."""
    z = np.zeros((1, 1, 3))
    assert ssim(z + 2.4e-15, z) == pytest.approx(1.0, abs=1e-12)
    assert ssim(z, z) == 1.0
    # one pixel: no variance, (2 a b + C1) / (a^2 + b^2 + C1) with C1 = 1e-4
    a, b = 0.5, 0.1
    assert ssim(z + a, z + b) == pytest.approx((2 * a * b + 1e-4) / (a * a + b * b + 1e-4), rel=1e-12)
    rng = np.random.default_rng(3)
    f, r = rng.random((2, 5, 3)), rng.random((2, 5, 3))
    got = ssim(f, r)  # 2 x 5: one window of all ten pixels
    assert -1.0 <= got <= 1.0 and got == pytest.approx(_ssim_window(luminance(f), luminance(r)), rel=1e-12)


def test_the_one_window_formula_is_scikit_images_at_the_centre_of_a_3x3_frame():
    """The oracle: scikit-image's SSIM map at the centre of a 3 x 3 frame with a 3 x 3 window is
    the SSIM of one window of those nine pixels (its sample covariance included)."""
    rng = np.random.default_rng(4)
    for _ in range(20):
        f, r = rng.random((3, 3)), rng.random((3, 3))
        _, smap = structural_similarity(r, f, data_range=1.0, win_size=3, full=True)
        assert _ssim_window(f, r) == pytest.approx(smap[1, 1], rel=1e-9, abs=1e-12)


def test_ssim_of_a_tiny_frame_over_a_mask_takes_the_masked_pixels():
    f = np.array([[[0.2] * 3, [0.9] * 3]])
    r = np.array([[[0.2] * 3, [0.1] * 3]])
    assert ssim(f, r, np.array([[True, False]])) == 1.0
    assert ssim(f, r) < 1.0
    assert math.isnan(ssim(f, r, np.zeros((1, 2), bool)))


# -- huge Jacobians at the public entry -------------------------------------------------------------

RNG_TEX = np.random.default_rng(31).random((8, 16, 3)).astype(np.float32)
BORDER = (0.3, 0.6, 0.9)


@settings(max_examples=400, deadline=None)
@given(scale=st.one_of(st.floats(1e13, 1e300), st.sampled_from([3e19, 1e30, 1e78, 1e154, 1e160, 1e300])),
       shape=st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).filter(lambda v: max(map(abs, v)) > 1e-3),
       u=st.floats(-1e3, 1e3), v=st.floats(-1e3, 1e3), name=st.sampled_from(sorted(filter_names())),
       wrap=st.sampled_from(["repeat", "mirror", "clamp", "border"]))
def test_any_huge_jacobian_gives_a_value_within_the_texels_and_border(scale, shape, u, v, name, wrap):
    """Was: supersample up to 1e78 from texels in [0, 1] past ~3e19 texels per pixel (int64
    overflow: reads past the texture), aniso and sat NaN at 1e160. The result equals that of the
    footprint scaled down to MAX_FOOTPRINT (the same shape)."""
    tex = Texture(RNG_TEX, wrap=wrap, border=BORDER)
    j = np.array(shape).reshape(1, 2, 2) * scale
    out = get_filter(name)(tex, [[u, v]], j, options=FilterOptions(max_aniso=16))[0]
    lo = np.minimum(RNG_TEX.min((0, 1)), BORDER) if wrap == "border" else RNG_TEX.min((0, 1))
    hi = np.maximum(RNG_TEX.max((0, 1)), BORDER) if wrap == "border" else RNG_TEX.max((0, 1))
    assert np.all(np.isfinite(out)) and np.all(out >= lo - 1e-9) and np.all(out <= hi + 1e-9), out
    capped = np.array(shape).reshape(1, 2, 2) * (MAX_FOOTPRINT / max(map(abs, shape)))
    # (to the rounding of the scaled J: an ulp of 2^32 texels moves a lookup by 1e-6 texels)
    np.testing.assert_allclose(out, get_filter(name)(tex, [[u, v]], capped, options=FilterOptions(max_aniso=16))[0], atol=1e-5)


@pytest.mark.parametrize("name", ["supersample", "sat", "aniso"])
@pytest.mark.parametrize("scale", [1e12, 3e19, 1e30, 1e160, 1e300])
def test_a_box_over_a_bordered_plane_gives_the_border_colour(name, scale):
    """A footprint 1e12 texels wide or more over a bordered 16 x 8 texture is the border colour to
    the texture's share of its area (below 1e-12): was 0 at 1e30 (aniso, supersample), NaN past 1e154."""
    tex = Texture(RNG_TEX, wrap="border", border=BORDER)
    j = np.array([[[scale, 0.3 * scale], [0.2 * scale, scale]]])
    np.testing.assert_allclose(get_filter(name)(tex, [[0.5, 0.5]], j)[0], BORDER, atol=1e-6)


def test_the_callers_jacobian_is_not_changed():
    tex = Texture(RNG_TEX)
    j = np.array([[[1e30, 0.0], [0.0, 1e30]]])
    get_filter("supersample")(tex, [[0.5, 0.5]], j)
    assert j[0, 0, 0] == 1e30


# -- render(fragments=...) of another scene ---------------------------------------------------------

def test_fragments_of_another_scene_are_refused_by_name():
    scene = parse_scene(SCENE)
    d = dict(SCENE, camera={"resolution": [24, 12]})
    other = render(parse_scene(d), filter_name="bilinear").fragments
    with pytest.raises(FilterError, match=r"the fragments are 24x12 but the scene's camera renders 16x16") as e:
        render(scene, filter_name="bilinear", fragments=other)
    assert "\n" not in str(e.value)
    two = dict(SCENE, objects=SCENE["objects"] + [dict(SCENE["objects"][0], distance=8)])
    both = render(parse_scene(two), filter_name="bilinear").fragments
    if both.source_object.max() >= 1:
        with pytest.raises(FilterError, match=r"the fragments hold object 1, the scene has 1 objects"):
            render(scene, filter_name="bilinear", fragments=both)
    mine = render(scene, filter_name="bilinear").fragments
    assert render(scene, filter_name="bilinear", fragments=mine).image.shape == (16, 16, 3)


# -- textures cannot be changed behind the toolkit's back -------------------------------------------

def test_texture_arrays_are_read_only_and_later_frames_unpoisoned():
    scene = parse_scene(SCENE)
    before = render(scene, filter_name="trilinear").image
    tex = scene.textures["t"]
    for arr in (tex.linear, tex.data, tex.frame_texels()[0]):
        with pytest.raises(ValueError, match="read-only"):
            arr[0, 0, 0] = 1e6
    np.testing.assert_array_equal(render(scene, filter_name="trilinear").image, before)
    grey = Texture(np.zeros((4, 4)))
    with pytest.raises(ValueError, match="read-only"):
        grey.frame_texels()[0][0, 0, 0] = 1.0
    src = np.zeros((4, 4, 3))
    t = Texture(src)
    src[:] = 1.0  # the caller's array stays the caller's: the texture kept its own copy
    assert t.linear.max() == 0.0 and src.flags.writeable


# -- superscript digits in peer names ---------------------------------------------------------------

@pytest.mark.parametrize("name", ["gl:aniso²", "mitsuba:spp³", "gl:aniso١٦", "mitsuba:spp" + "9" * 5000])
def test_peer_names_with_non_ascii_or_endless_digits_are_one_line_errors(name):
    """``str.isdigit`` accepts superscripts and other scripts' digits, ``int`` refuses the first:
    was a ValueError traceback on the CLI, in scenes and in studies."""
    with pytest.raises(FilterError) as e:
        check_method(name)
    assert "\n" not in str(e.value) and "ASCII digits" in str(e.value)


def test_superscripts_on_the_cli_in_scenes_and_in_studies(tmp_path, capsys):
    from test_hostile import toml_doc

    scene = tmp_path / "s.toml"
    scene.write_text(toml_doc(SCENE))
    for argv in (["render", scene, "--filter", "gl:aniso²", "-o", tmp_path / "o.exr"],):
        assert main([str(a) for a in argv]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "ASCII digits" in err, err
    bad = tmp_path / "bad.toml"
    bad.write_text(toml_doc(dict(SCENE, render={"filter": "mitsuba:spp³"})))
    assert main(["render", str(bad), "-o", str(tmp_path / "o.exr")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "ASCII digits" in err, err
    study = tmp_path / "study.toml"
    study.write_text(toml_doc({"axes": {"resolution": [8]}, "filters": [{"name": "gl:aniso²"}], "metrics": {"compute": ["rmse"]}}))
    assert main(["study", str(study), "-o", str(tmp_path / "r"), "-q", "--workers", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "ASCII digits" in err, err
