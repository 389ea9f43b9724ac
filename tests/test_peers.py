"""Peer methods (`aliasing.methods`, `aliasing.peers`): names, the one-line missing-extra error,
and the alignment check every peer frame passes (`aliasing.alignment`), shown to catch a
mirrored, upside-down, v-flipped, half-pixel-shifted or sRGB-encoded frame drawn by a real GL
whose conventions were broken on purpose, on an asymmetric scene."""

import dataclasses
import sys

import numpy as np
import pytest

from aliasing import methods
from aliasing.alignment import diagnose
from aliasing.errors import AlignmentError, FilterError, MissingComponentError
from aliasing.filters import FilterOptions
from aliasing.peers import gl as glpeer
from aliasing.render import check_peer_frame, own_bilinear, render
from aliasing.texture.colour_space import encode
from peer_scenes import asymmetric_scene


def test_method_names_hold_filters_reference_and_peers():
    names = methods.method_names()
    assert names.index("reference") > names.index("trilinear")
    assert {"gl:nearest", "gl:linear", "gl:trilinear", "gl:aniso4", "gl:aniso16"} <= set(names)
    assert methods.check_method("gl:aniso3") == "gl:aniso3"  # any N in 2..16, not only the listed ones
    assert not any(":" in n for n in methods.method_names(peers=False))


@pytest.mark.parametrize("bad, words", [("gl:aniso1", "[2, 16]"), ("gl:aniso17", "[2, 16]"), ("gl:anisox", "[2, 16]"),
                                        ("gl:trilinaer", "did you mean 'trilinear'"), ("gll:linear", "did you mean 'gl'"),
                                        ("trilinaer", "did you mean 'trilinear'")])
def test_bad_method_names_say_what_is_valid(bad, words):
    with pytest.raises(FilterError) as e:
        methods.check_method(bad)
    assert words in str(e.value)


def test_a_peer_refuses_options_it_would_ignore():
    scene = asymmetric_scene(24, 16)
    with pytest.raises(FilterError, match="gl:trilinear cannot honour the option.*lod_bias"):
        render(scene, filter_name="gl:trilinear", options=FilterOptions(lod_bias=1.0))


def test_a_missing_peer_fails_in_one_line_naming_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "moderngl", None)  # as if not installed
    with pytest.raises(MissingComponentError) as e:
        render(asymmetric_scene(24, 16), filter_name="gl:linear")
    msg = str(e.value)
    assert "\n" not in msg and "pip install -e '.[peers]'" in msg and "moderngl" in msg


@pytest.fixture(scope="module")
def scene():
    return asymmetric_scene()


@pytest.fixture(scope="module")
def frags(scene):
    return render(scene, filter_name="bilinear", diagnostics=True).fragments  # with the Jacobian (oiio: reads it)


def test_gl_frames_of_the_asymmetric_scene_are_aligned(scene, frags):
    for name in ("gl:nearest", "gl:linear", "gl:trilinear", "gl:aniso16"):
        f = render(scene, filter_name=name, fragments=frags)
        assert f.alignment.aligned and f.alignment.coverage_agreement == 1.0, (name, f.alignment)
    # GL's bilinear is ours within float32 uv (see test_gl_peer for the bound)
    lin = render(scene, filter_name="gl:linear", fragments=frags)
    d = np.abs(lin.image - own_bilinear(scene, frags))[frags.mask].max(axis=1)
    assert np.mean(d <= 1 / 255) >= 0.995


def _broken_gl(scene, monkeypatch, *, mirror=False, shift_px=(0.0, 0.0)):
    """A real GL frame with the projection broken: x mirrored, or the image moved (pixels)."""
    cam = scene.camera
    proper = glpeer.gl_projection

    def broken(c):
        m = proper(c).astype(np.float64)
        if mirror:
            m[0] *= -1
        # NDC spans W/2 pixels per unit: a shift of s pixels adds 2 s / W (times w = -z_eye, row 3)
        m[0] += 2 * shift_px[0] / cam.width * m[3]
        m[1] -= 2 * shift_px[1] / cam.height * m[3]  # rows down are NDC y down
        return m.astype("f4")

    monkeypatch.setattr(glpeer, "gl_projection", broken)
    return glpeer.draw(scene, "linear")


@pytest.mark.parametrize("kind, expect", [("mirror", "mirrored left-right"), ("half", "shifted half a pixel right"),
                                          ("half_down", "shifted half a pixel down"), ("one", "shifted one pixel right")])
def test_a_broken_projection_is_named(scene, frags, monkeypatch, kind, expect):
    shift = {"half": (0.5, 0.0), "half_down": (0.0, 0.5), "one": (1.0, 0.0)}.get(kind, (0.0, 0.0))
    peer = _broken_gl(scene, monkeypatch, mirror=kind == "mirror", shift_px=shift)
    with pytest.raises(AlignmentError) as e:
        check_peer_frame(scene, frags, peer.image, peer.coverage, "the broken frame")
    assert expect in str(e.value), str(e.value)


def test_an_unflipped_readback_is_upside_down(scene, frags):
    peer = glpeer.draw(scene, "linear")
    with pytest.raises(AlignmentError, match="upside down"):
        check_peer_frame(scene, frags, peer.image[::-1], peer.coverage[::-1], "the frame")


def test_a_v_flipped_texture_is_named(scene, frags):
    """The peer drawing v = 1 - v (OpenGL's habit with bottom-up images) on the same geometry."""
    mesh = scene.objects[0].mesh
    flipped = dataclasses.replace(scene, objects=[dataclasses.replace(scene.objects[0], mesh=type(mesh)(
        mesh.positions, np.stack([mesh.uv[:, 0], 1.0 - mesh.uv[:, 1]], 1), mesh.triangles))])
    peer = glpeer.draw(flipped, "linear")
    with pytest.raises(AlignmentError, match="texture v flipped"):
        check_peer_frame(scene, frags, peer.image, peer.coverage, "the frame")


def test_an_srgb_encoded_frame_is_named(scene, frags):
    peer = glpeer.draw(scene, "linear")
    a = diagnose(encode(peer.image, "srgb"), own_bilinear(scene, frags), frags.mask, coverage=peer.coverage)
    assert a.verdict == "sRGB-encoded", a


def test_a_frame_of_the_wrong_size_is_named(scene, frags):
    a = diagnose(np.zeros((96, 64, 3)), own_bilinear(scene, frags), frags.mask)
    assert a.verdict == "wrong size" and "transposed" in a.message and "96x64" in a.message


def test_a_mirrored_symmetric_scene_is_not_a_false_alarm():
    """The checker floor is mirror-symmetric: the mirror fits it as well as the frame, so no verdict
    but "aligned" may come of it (the ratio rule)."""
    import tomllib
    from pathlib import Path

    from aliasing.scene import parse_scene

    p = Path(__file__).resolve().parents[1] / "studies" / "oblique_plane.toml"
    d = tomllib.loads(p.read_text())
    d["camera"]["resolution"] = [64, 64]
    s = parse_scene(d, base=p.parent)
    f = render(s, filter_name="gl:trilinear")
    assert f.alignment.aligned


def test_oiio_frames_are_aligned_and_nomip_is_our_bilinear(scene, frags):
    """OpenImageIO computes its lookups in float32: on this scene (48-texel texture, uv < 2) its
    rounding is below 1e-6 x 96 texels, far below 1/255, so the rule is the same as ours."""
    for name in ("oiio:nomip", "oiio:onelevel", "oiio:trilinear", "oiio:aniso", "oiio:trilinear-bicubic"):
        f = render(scene, filter_name=name, fragments=frags)
        assert f.alignment.aligned, (name, f.alignment)
    d = np.abs(render(scene, filter_name="oiio:nomip", fragments=frags).image - own_bilinear(scene, frags))[frags.mask]
    assert d.max() <= 1 / 255
    assert methods.check_method("oiio:aniso-bilinear") == "oiio:aniso"  # one spelling per state
    with pytest.raises(FilterError, match="did you mean 'bicubic'"):
        methods.check_method("oiio:aniso-bicubc")


def test_mitsuba_converges_to_the_box_average_of_the_bilinear_texture(scene, frags):
    """Mitsuba's spp stratified jittered samples of the bilinear texture at the exact uv, and our
    supersample filter (32 x 32 lookups, nearly the exact box average), estimate the same
    integral. Stratified sampling of a function varying by at most L per pixel has a per-pixel
    error std <= L / (sqrt(12) N) for N samples (each of the N strata of width 1/sqrt(N) adds a
    variance <= (L / sqrt(N))^2 / 12, the mean divides by N^2); the texture's 4-texel checks
    magnified about 2x give L <= 2, so the mean difference must stay below 2 / (sqrt(12) N)."""
    from aliasing.alignment import _erode

    inner = _erode(frags.mask, 1)  # silhouette pixels: Mitsuba averages the covered part only
    ss = render(scene, filter_name="supersample", options=FilterOptions(supersample=32), fragments=frags).image
    for n in (64, 256):
        f = render(scene, filter_name=f"mitsuba:spp{n}", fragments=frags)
        assert f.alignment.aligned and f.alignment.coverage_agreement == 1.0, f.alignment
        assert np.abs(f.image - ss)[inner].mean() < 2 / (np.sqrt(12) * n), n


def test_a_study_naming_a_missing_peer_fails_before_any_work(monkeypatch, tmp_path):
    from aliasing.study.runner import run_study
    from aliasing.study.spec import parse_study

    study = parse_study({"axes": {"resolution": [16]}, "filters": ["trilinear", "mitsuba:spp16"], "metrics": {"compute": ["rmse"]}})
    monkeypatch.setitem(sys.modules, "mitsuba", None)
    with pytest.raises(MissingComponentError, match=r"mitsuba: peer methods .*pip install -e '\.\[peers\]'"):
        run_study(study, tmp_path / "out", workers=1, progress=False)
    assert not (tmp_path / "out").exists()  # nothing was written
