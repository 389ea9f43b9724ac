"""Reliability: bad input, faults and numerical hard cases across the toolkit (issue 9)."""

import math
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from aliasing.camera import Camera, depth_from_z
from aliasing.errors import AliasingError, SceneError
from aliasing.filters import FilterOptions, filter_names, get_filter
from aliasing.filters.lod import lod
from aliasing.geometry import Mesh, checker_plane
from aliasing.raster import rasterize
from aliasing.render import render
from aliasing.scene import parse_scene
from aliasing.texture import Texture

ROOT = Path(__file__).resolve().parents[1]
CI_EXAMPLES = 1000  # properties run at least this many examples


# -- bad input ------------------------------------------------------------------------------------
def test_resolution_beyond_memory_is_refused_before_allocating():
    with pytest.raises(SceneError, match=r"camera.resolution 16384x16384 needs about .* GiB .* lower camera.resolution"):
        parse_scene({"camera": {"resolution": [16384, 16384]}, "objects": [{"type": "checker_plane"}]})


@pytest.mark.parametrize("shape", [(1, 1), (1, 9), (9, 1), (1, 1, 4)])
def test_tiny_textures_work_with_every_filter(shape):
    data = np.random.default_rng(0).random(shape)
    tex = Texture(data)
    uv = np.random.default_rng(1).uniform(-3, 3, (50, 2))
    jac = np.random.default_rng(2).normal(0, 5, (50, 2, 2))
    for name in filter_names():
        out = get_filter(name)(tex, uv, jac)
        lin = tex.linear  # float32 texels
        assert np.all(np.isfinite(out)) and out.min() >= float(lin.min()) - 1e-9 and out.max() <= float(lin.max()) + 1e-9, name


def test_huge_textures_are_refused_with_a_clear_error():
    with pytest.raises(AliasingError, match="texture sides must be <= 32768"):
        Texture(np.zeros((1, 40000), np.float32))


def test_camera_inside_or_behind_everything_gives_an_empty_frame_not_an_error():
    s = parse_scene({"camera": {"resolution": [16, 16], "target": [0, 0, -1]}, "objects": [{"type": "grid", "translate": [0, 0, 5]}]})
    f = render(s)
    assert not f.mask.any() and np.all(np.isfinite(f.image))


# -- a fuzz test over scene files -------------------------------------------------------------------
_num = st.one_of(st.integers(-5, 5000), st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0, 1, 2, 90, 180, -1]))
_val = st.recursive(st.one_of(_num, st.text(max_size=6), st.booleans()), lambda c: st.lists(c, max_size=4), max_leaves=8)
_keys = {
    "camera": ["position", "target", "up", "fov_y", "resolution", "near", "far", "projection", "ortho_height", "fov"],
    "textures.t": ["kind", "size", "checks", "colors", "encoding", "wrap", "border", "path"],
    "objects": ["type", "size", "repeats", "distance", "obliquity", "rotation", "subdivisions", "positions", "uvs", "triangles",
                "width", "height", "translate", "rotate", "texture", "uv0", "uv1"],
    "render": ["filter", "interpolation", "background", "options"],
}
_good = {"camera.resolution": [8, 8], "objects.type": "checker_plane", "textures.t.kind": "checker"}


@st.composite
def scene_dicts(draw):
    d = {"camera": {"resolution": [8, 8]}, "textures": {"t": {"kind": "checker", "size": 8, "checks": 2}},
         "objects": [{"type": draw(st.sampled_from(["checker_plane", "grid", "plane", "mesh", "cube"]))}], "render": {}}
    for section, keys in _keys.items():
        for key in draw(st.lists(st.sampled_from(keys), max_size=4, unique=True)):
            value = draw(st.one_of(_val, st.sampled_from(["perspective", "orthographic", "srgb", "repeat", "mirror", "border",
                                                           "trilinear", "ewa", "affine", "bilinear"])))
            if section == "camera" and key == "resolution" and not (isinstance(value, list) and len(value) == 2 and all(isinstance(x, int) and 0 < x <= 64 for x in value)):
                continue  # keep fuzzed frames small; the range checks have their own tests
            if section == "textures.t" and key == "size" and not (isinstance(value, int) and 0 < value <= 64):
                continue
            target = {"camera": d["camera"], "textures.t": d["textures"]["t"], "objects": d["objects"][0], "render": d["render"]}[section]
            target[key] = value
    if draw(st.booleans()):
        d[draw(st.sampled_from(["camerra", "object", "texture"]))] = {}
    return d


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scene_dicts())
def test_fuzzed_scene_files_raise_only_scene_errors_and_render_finite_frames(data):
    try:
        scene = parse_scene(data)
    except SceneError:
        return
    frame = render(scene)
    assert np.all(np.isfinite(frame.image))


# -- numerics -------------------------------------------------------------------------------------
@settings(max_examples=CI_EXAMPLES, deadline=None)
@given(pts=st.lists(st.tuples(st.floats(-0.9, 0.9), st.floats(-0.9, 0.9), st.floats(0.2, 50.0)), min_size=3, max_size=3))
def test_barycentrics_finite_and_summing_to_one(pts):
    """For any triangle in front of the camera, covered pixels have finite barycentrics summing to
    1 within 4 ulp (alpha2 = 1 - alpha0 - alpha1 rounds twice) and finite uv and Jacobian."""
    cam = Camera(width=12, height=12, fov_y=90)
    p = np.array([[x * z, y * z, z] for x, y, z in pts])
    f = rasterize(Mesh(cam.to_world(p), np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]), [[0, 1, 2]]), cam)
    b = f.bary[f.mask]
    assert np.all(np.isfinite(b)) and np.all(np.isfinite(f.uv)) and np.all(np.isfinite(f.duv))
    assert np.all(np.abs(b.sum(axis=1) - 1.0) <= 4 * np.finfo(float).eps)


@settings(max_examples=CI_EXAMPLES, deadline=None)
@given(j=st.lists(st.one_of(st.just(0.0), st.floats(-1e12, 1e12), st.floats(-1e-12, 1e-12)), min_size=4, max_size=4),
       u=st.floats(-1e5, 1e5), v=st.floats(-1e5, 1e5), name=st.sampled_from(sorted(filter_names())),
       wrap=st.sampled_from(["repeat", "mirror", "clamp", "border"]))
def test_every_filter_output_within_the_texels_it_can_read(j, u, v, name, wrap):
    data = np.random.default_rng(31).random((8, 16, 1)).astype(np.float32)
    tex = Texture(data, wrap=wrap, border=(0.5,))
    out = get_filter(name)(tex, [[u, v]], np.array(j).reshape(1, 2, 2), options=FilterOptions(max_aniso=16))[0, 0]
    lo, hi = min(float(data.min()), 0.5), max(float(data.max()), 0.5)
    assert math.isfinite(out) and lo - 1e-9 <= out <= hi + 1e-9


@settings(max_examples=CI_EXAMPLES, deadline=None)
@given(a=st.floats(0.011, 999.0), b=st.floats(0.011, 999.0))
def test_depth_monotone_in_z(a, b):
    if a < b:
        assert depth_from_z(a, 0.01, 1000.0) <= depth_from_z(b, 0.01, 1000.0)


@settings(max_examples=CI_EXAMPLES, deadline=None)
@given(d1=st.floats(0.5, 200.0), d2=st.floats(0.5, 200.0), obl=st.floats(0.0, 80.0))
def test_lod_monotone_in_distance(d1, d2, obl):
    """The same plane further away: the pixel at the image centre sees more texels per pixel."""
    if d1 > d2:
        d1, d2 = d2, d1
    cam = Camera(width=5, height=5, fov_y=40)
    lams = []
    for d in (d1, d2):
        f = rasterize(checker_plane(cam, size=1e4, repeats=1e3, distance=d, obliquity=obl), cam)
        lams.append(lod(f.texel_jacobian(256, 256, where=np.eye(5, dtype=bool) & False | (np.arange(25).reshape(5, 5) == 12)),
                        FilterOptions(min_lod=-100))[0])
    assert lams[0] <= lams[1] + 1e-9


# -- faults: SIGKILL at random points, resume to exactly the uninterrupted rows --------------------------
STUDY = """
[axes]
distance = [2, 3, 5, 8]
obliquity = [0, 45, 70, 85]
texture_size = [64]
checks = [8]
resolution = [32]
[[filters]]
name = "bilinear"
[[filters]]
name = "trilinear"
[[filters]]
name = "reference"
[metrics]
compute = ["aliasing_error", "rmse", "blur"]
repeats = 1
"""


def _rows(d):
    df = pd.read_csv(d / "results.csv")
    keep = [c for c in df.columns if not c.startswith(("time_", "env_"))]
    return df[keep].sort_values(["distance", "obliquity", "filter"]).reset_index(drop=True)


def test_sweep_killed_at_20_random_points_resumes_to_exactly_the_uninterrupted_rows(tmp_path):
    study = tmp_path / "kill.toml"
    study.write_text(STUDY)
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    cmd = [sys.executable, "-m", "aliasing", "study", str(study), "--workers", "1", "-q"]
    clean = tmp_path / "clean"
    subprocess.run(cmd + ["-o", str(clean)], check=True, env=env, capture_output=True)
    killed = tmp_path / "killed"
    rng = random.Random(20261213)
    kills = 0
    while kills < 20:
        p = subprocess.Popen(cmd + ["-o", str(killed)], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(rng.uniform(0.3, 2.5))
        if p.poll() is None:
            p.send_signal(signal.SIGKILL)
            kills += 1
        p.wait()
        if p.returncode == 0:  # finished before the kill: start over so every kill lands mid-sweep
            for f in (killed / "cells").glob("*.json"):
                f.unlink()
    subprocess.run(cmd + ["-o", str(killed)], check=True, env=env, capture_output=True)
    a, b = _rows(clean), _rows(killed)
    assert len(b) == 16 * 3 and b["cell"].is_unique
    pd.testing.assert_frame_equal(a, b, check_exact=True)
