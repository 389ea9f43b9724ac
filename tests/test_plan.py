"""The effect planner: every skipped effect gives the full path's answer, and counters show it did not run."""

from pathlib import Path

import numpy as np
import pytest

from aliasing.cli import main
from aliasing.plan import Plan, make_plan
from aliasing.render import render
from aliasing.scene import load_scene, parse_scene
from aliasing.study.runner import run_study
from aliasing.study.spec import parse_study

EXAMPLE = Path(__file__).resolve().parents[1] / "studies" / "oblique_plane.toml"


def _scene(camera=None, objects=None, texture=None, filt="bilinear"):
    return parse_scene({
        "camera": camera or {"resolution": [96, 96], "fov_y": 60},
        "textures": {"t": texture or {"kind": "checker", "size": 128, "checks": 8}},
        "objects": objects or [{"type": "checker_plane", "size": 6, "repeats": 3, "distance": 3, "obliquity": 60}],
        "render": {"filter": filt},
    })


def _same(a, b, bound=0.0):
    np.testing.assert_array_equal(a.mask, b.mask)
    assert np.abs(a.image - b.image).max() <= bound


def test_orthographic_camera_skips_perspective_correction():
    s = _scene(camera={"resolution": [64, 64], "projection": "orthographic", "ortho_height": 4})
    plan = make_plan(s)
    assert not plan.on("perspective")
    frame, full = render(s), render(s, plan=Plan.full())
    assert frame.counters["perspective_pixels"] == 0
    _same(frame, full)


def test_constant_depth_triangles_skip_perspective_correction():
    """Facing the camera (obliquity 0) every triangle has one depth: alpha = alpha' exactly in
    exact arithmetic; in floating point the perspective-correct formula rounds, so the bound is a few ulp."""
    s = _scene(objects=[{"type": "checker_plane", "size": 2, "repeats": 3, "distance": 3, "obliquity": 0}], filt="trilinear")
    assert not make_plan(s).on("perspective")
    frame, full = render(s), render(s, plan=Plan.full())
    assert frame.counters["perspective_pixels"] == 0 and full.counters["perspective_pixels"] == full.counters["pixels_written"] > 0
    np.testing.assert_allclose(frame.fragments.uv[frame.mask], full.fragments.uv[full.mask], rtol=0, atol=1e-14)
    _same(frame, full, bound=1e-12)


def test_clipping_only_when_a_vertex_is_behind_the_near_plane():
    inside = _scene()
    assert not make_plan(inside).on("clipping") and render(inside).counters["clipped_triangles"] == 0
    crossing = load_scene(EXAMPLE)
    assert make_plan(crossing).on("clipping") and render(crossing).counters["clipped_triangles"] == 2


def test_single_plane_skips_the_z_buffer_and_renders_identically():
    s = _scene()
    assert not make_plan(s).on("z_buffer")
    frame, full = render(s), render(s, plan=Plan.full())
    assert frame.counters["depth_tests"] == 0 and full.counters["depth_tests"] > 0
    _same(frame, full)
    two = _scene(objects=[{"type": "checker_plane", "distance": 3}, {"type": "grid", "translate": [0, 0, 5]}])
    assert make_plan(two).on("z_buffer") and render(two).counters["depth_tests"] > 0


@pytest.mark.parametrize("filt", ["point", "bilinear", "reference"])
def test_footprint_free_filters_compute_no_jacobian(filt):
    s = _scene(filt=filt)
    assert not make_plan(s).on("footprints")
    assert make_plan(s, diagnostics=True).on("footprints") == (filt != "reference")
    frame, full = render(s), render(s, plan=Plan.full())
    assert frame.counters["jacobians"] == 0 and frame.fragments.duv is None
    _same(frame, full)


def test_pyramids_only_for_the_filters_that_read_them_and_only_touched_levels():
    bil = _scene(filt="bilinear")
    frame = render(bil)
    assert frame.counters["pyramid_levels"] == frame.counters["rip_levels"] == frame.counters["sat_tables"] == 0
    # magnified everywhere (a big texture close up): trilinear touches level 0 alone
    near = _scene(objects=[{"type": "checker_plane", "size": 1, "repeats": 0.25, "distance": 2, "obliquity": 0}],
                  texture={"kind": "checker", "size": 64, "checks": 8}, filt="trilinear")
    f = render(near)
    assert f.counters["pyramid_levels"] == 1 and f.counters["rip_levels"] == 0
    full = render(_scene(objects=[{"type": "checker_plane", "size": 1, "repeats": 0.25, "distance": 2, "obliquity": 0}],
                         texture={"kind": "checker", "size": 64, "checks": 8}, filt="trilinear"), plan=Plan.full())
    assert full.counters["pyramid_levels"] == 7 and full.counters["rip_levels"] == 49
    _same(f, full)
    assert render(_scene(filt="rip")).counters["rip_levels"] > 0


def test_colour_decoding_only_for_srgb_textures():
    assert not make_plan(_scene()).on("decode")
    assert make_plan(_scene(texture={"kind": "checker", "size": 64, "checks": 8, "encoding": "srgb"})).on("decode")


def test_reference_and_temporal_frames_only_when_a_metric_needs_them(tmp_path):
    s = _scene(filt="trilinear")
    assert not make_plan(s).on("reference") and make_plan(s, metrics=("rmse",)).on("reference")
    assert make_plan(s, filter_name="reference").on("reference")
    assert not make_plan(s, metrics=("rmse",), temporal_frames=4).on("temporal")
    assert make_plan(s, metrics=("flicker",), temporal_frames=4).on("temporal")
    base = {"axes": {"distance": [3.0], "obliquity": [60.0], "texture_size": [64], "checks": [8], "resolution": [32]},
            "filters": [{"name": "trilinear"}]}
    no_flicker = run_study(parse_study({**base, "metrics": {"compute": ["rmse"], "repeats": 1}}), tmp_path / "a", workers=1, progress=False)
    flick = run_study(parse_study({**base, "metrics": {"compute": ["rmse", "flicker"], "repeats": 1, "flicker_frames": 3}}),
                      tmp_path / "b", workers=1, progress=False)
    assert no_flicker["temporal_frames"].tolist() == [0] and flick["temporal_frames"].tolist() == [3]
    assert no_flicker["rmse"].tolist() == flick["rmse"].tolist()


def test_plan_cli(capsys):
    assert main(["plan", str(EXAMPLE), "--filter", "trilinear"]) == 0
    out = capsys.readouterr().out
    for effect in ("perspective", "clipping", "z_buffer", "footprints", "pyramids", "decode", "reference", "temporal"):
        assert effect in out
    assert "one flat plane or grid" in out and "expected cost" in out
    assert main(["plan", str(EXAMPLE), "--filter", "trilinaer"]) == 2


def test_study_follows_the_plan_and_equals_the_full_path(tmp_path):
    study = parse_study({"axes": {"distance": [3.0], "obliquity": [0.0, 70.0], "texture_size": [64], "checks": [8], "resolution": [32]},
                         "filters": [{"name": n} for n in ("bilinear", "trilinear", "ewa")],
                         "metrics": {"compute": ["aliasing_error", "rmse", "flicker"], "repeats": 1, "flicker_frames": 2}})
    planned = run_study(study, tmp_path / "p", workers=1, progress=False)
    full = run_study(study, tmp_path / "f", workers=1, progress=False, full=True)
    cols = ["aliasing_error", "rmse", "flicker", "mean_lod"]
    np.testing.assert_allclose(planned.sort_values(["obliquity", "filter"])[cols].to_numpy(),
                               full.sort_values(["obliquity", "filter"])[cols].to_numpy(), rtol=0, atol=1e-12)
