"""Hostile and careless input (issue 19): no crash, no hang, no traceback, no silent pass, no
half-written file. One test per class, hypothesis where the class is a range."""

from __future__ import annotations

import json
import math
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from aliasing import limits
from aliasing.cli import main
from aliasing.errors import SceneError
from aliasing.file_reference import toml_key, toml_value
from aliasing.filters import FilterOptions, get_filter
from aliasing.render import render
from aliasing.scene import parse_scene
from aliasing.texture import checkerboard

ROOT = Path(__file__).resolve().parents[1]
FAST = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])


def run_cli(argv, capsys):
    """(exit code, stderr) of the CLI run in-process; a traceback would fail the test itself."""
    try:
        rc = main([str(a) for a in argv])
    except SystemExit as e:  # argparse
        rc = e.code
    err = capsys.readouterr().err
    return rc, err


def one_line_error(err: str, *fields):
    lines = [ln for ln in err.strip().splitlines() if ": error: " in ln]
    assert len(lines) == 1, err
    assert "Traceback" not in err, err
    for f in fields:
        assert f in lines[0], (f, lines[0])
    return lines[0]


def toml_doc(d: dict) -> str:
    lines = []
    for key, v in d.items():
        if not isinstance(v, (dict, list)) or (isinstance(v, list) and not all(isinstance(x, dict) for x in v)) or v == []:
            lines.append(f"{json.dumps(key)} = {toml_value(v)}")
    for key, v in d.items():
        if isinstance(v, dict):
            lines.append(f"[{json.dumps(key)}]")
            lines += [f"{toml_key(k)} = {toml_value(x)}" for k, x in v.items()]
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            for x in v:
                lines.append(f"[[{json.dumps(key)}]]")
                lines += [f"{toml_key(k)} = {toml_value(y)}" for k, y in x.items()]
    return "\n".join(lines) + "\n"


SCENE = {"camera": {"resolution": [8, 8]}, "textures": {"t": {"kind": "checker", "size": 8, "checks": 2}},
         "objects": [{"type": "checker_plane", "obliquity": 60, "repeats": 4}]}
STUDY = {"axes": {"distance": [4], "obliquity": [60], "resolution": [8], "texture_size": [16], "checks": [4]},
         "filters": [{"name": "bilinear"}], "metrics": {"compute": ["rmse", "aliasing_error", "blur"], "repeats": 1}}


def _scene(**sections):
    d = json.loads(json.dumps(SCENE))
    for k, v in sections.items():
        d[k] = v if not isinstance(v, dict) or k not in d or not isinstance(d[k], dict) else {**d[k], **v}
    return d


# -- crashes and hangs ------------------------------------------------------------------------------
MIP_FILTERS = ("mip_nearest", "trilinear", "rip", "aniso", "ewa")


@settings(max_examples=60, **FAST)
@given(lod=st.one_of(st.floats(-1e12, 0.0), st.sampled_from([-1e9, -10.0, -3.0, -math.inf])), bias=st.one_of(
    st.floats(-1e12, 0.0), st.just(-math.inf)), seed=st.integers(0, 2**16))
def test_negative_lod_clamps_to_level_0_in_every_mip_filter(lod, bias, seed):
    """min_lod = max_lod <= 0 or any bias <= 0 at min_lod = 0 gives the level-0 result (ewa read
    below its pyramid before: segfault, SystemError, wrong pixels, OverflowError)."""
    tex = checkerboard(32, 4)
    rng = np.random.default_rng(seed)
    uv = rng.uniform(-1, 2, (64, 2))
    jac = rng.normal(0, 6, (64, 2, 2))
    for name in MIP_FILTERS:
        f = get_filter(name)
        base = f(tex, uv, jac, options=FilterOptions(min_lod=0.0, max_lod=0.0))
        assert np.allclose(f(tex, uv, jac, options=FilterOptions(min_lod=lod, max_lod=lod)), base, atol=1e-12), name
        out = f(tex, uv, jac, options=FilterOptions(lod_bias=bias, max_lod=0.0))
        assert np.allclose(out, base, atol=1e-12), name


@pytest.fixture(scope="module")
def reference_compiled():
    """The reference's kernels compiled (or loaded from the cache) before anything is timed: the
    bound below is on the work, not on a first call's compilation (11 s once, after a change
    to a module the kernels import)."""
    render(parse_scene(_scene(camera={"resolution": [8, 8]}, render={"filter": "reference"})))


@settings(max_examples=40, **FAST)
@given(near=st.sampled_from([1e-6, 1e-3, 1.0]), ratio=st.sampled_from([10.0, 1e4, limits.MAX_FAR_NEAR]),
       size=st.sampled_from([limits.MIN_LENGTH, 1e-3, 1.0, 1e3, limits.MAX_COORD]),
       distance=st.sampled_from([limits.MIN_LENGTH, 1.79e-4, 1.0, 1e3, 5e5, limits.MAX_COORD]),
       repeats=st.sampled_from([1.0, 360.0, 1e4, limits.MAX_REPEATS]), obliquity=st.sampled_from([0.0, 45.0, 89.0, 89.99, 90.0]),
       fov=st.sampled_from([1.0, 60.0, 120.0, 179.0]))
def test_reference_work_is_bounded_for_any_accepted_ratio(reference_compiled, near, ratio, size, distance, repeats, obliquity, fov):
    """Any scene within the limits renders its reference finite and in bounded time (segfaults
    and runs of minutes on 8 x 8 frames before)."""
    d = _scene(camera={"resolution": [8, 8], "fov_y": fov, "near": near, "far": near * ratio},
               textures={"t": {"kind": "checker", "size": 64, "checks": 64}},
               objects=[{"type": "checker_plane", "size": size, "distance": distance, "repeats": repeats, "obliquity": obliquity}],
               render={"filter": "reference"})
    try:
        scene = parse_scene(d)
    except SceneError as e:
        assert "\n" not in str(e)
        return
    t0 = time.perf_counter()
    frame = render(scene)
    # the reference bounds each pixel's work by REFERENCE_PIXEL_WORK units (cell crossings and
    # point samples, 30-50 ns each: `aliasing.limits`, `aliasing.reference.CELL_BUDGET`); 200 ns
    # a unit, four times the dearer, gives 54 s for these 64 pixels. The scenes this guards
    # against ran for minutes; one within the limits (every pixel at the limit) takes 8 s in the
    # machine's slow phases and failed the underived 10 s bound this replaced, in CI.
    bound = 64 * limits.REFERENCE_PIXEL_WORK * 200e-9
    assert time.perf_counter() - t0 < bound
    assert np.all(np.isfinite(frame.image))


def test_extreme_ratios_are_refused_at_the_edge(capsys, tmp_path):
    for cam, field in (({"near": 1e-6, "far": 1e12}, "camera.far"), ({"near": 1e-9}, "camera.near"),
                       ({"position": [1e300, 0, 0]}, "camera.position"), ({"target": [0, 0, 1e12]}, "camera.target")):
        p = tmp_path / "s.toml"
        p.write_text(toml_doc(_scene(camera={"resolution": [8, 8], **cam})))
        rc, err = run_cli(["render", p, "-o", tmp_path / "o.png"], capsys)
        assert rc == 2
        line = one_line_error(err, field)
        assert "camera.up" not in line


def test_a_huge_study_prints_its_size_and_is_refused_without_yes(capsys, tmp_path):
    d = json.loads(json.dumps(STUDY))
    d["axes"] = {"distance": {"geometric": [1, 64, 1000]}, "obliquity": list(range(0, 90, 1)), "rotation": list(range(0, 100))}
    p = tmp_path / "big.toml"
    p.write_text(toml_doc(d))
    rc, err = run_cli(["study", p, "-o", tmp_path / "r", "-q"], capsys)
    assert rc == 2
    one_line_error(err, "9,000,000 scenarios", "cells", "split")
    d["axes"]["rotation"] = [0, 1]
    p.write_text(toml_doc(d))
    rc, err = run_cli(["study", p, "-o", tmp_path / "r", "-q"], capsys)
    assert rc == 2
    one_line_error(err, "180,000 scenarios", "--yes", "about")
    assert not (tmp_path / "r").exists()  # refused before anything was written


def test_a_study_says_its_cell_count_and_estimate_before_starting(tmp_path, capsys):
    p = tmp_path / "s.toml"
    p.write_text(toml_doc(STUDY))
    rc, err = run_cli(["study", p, "-o", tmp_path / "r", "-q", "--workers", "1"], capsys)
    assert rc == 0, err
    assert "1 scenario x 1 filter = 1 cell, 1 to compute (under 1 s on 1 process)" in err


def test_a_report_the_study_cannot_feed_is_refused_before_the_sweep(tmp_path, capsys):
    """--report on a study that computes none of the report's metrics: one line naming the
    missing metrics and the fix, and no cell computed (it used to fail after the whole sweep)."""
    d = json.loads(json.dumps(STUDY))
    d["metrics"]["compute"] = ["rmse"]
    p = tmp_path / "s.toml"
    p.write_text(toml_doc(d))
    rc, err = run_cli(["study", p, "-o", tmp_path / "r", "-q", "--workers", "1", "--report", tmp_path / "r.html"], capsys)
    assert rc == 2
    one_line_error(err, "--report", "aliasing_error, blur", "[metrics] compute")
    assert not (tmp_path / "r").exists() and not (tmp_path / "r.html").exists()


def _children(pid):
    import psutil

    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []


def test_sigkill_of_the_study_leaves_no_workers_and_the_next_run_cleans_its_temporaries(tmp_path):
    import psutil

    d = json.loads(json.dumps(STUDY))
    d["axes"]["distance"] = [2, 3, 4, 5, 6, 7, 8, 9]
    d["axes"]["resolution"] = [64]
    p = tmp_path / "s.toml"
    p.write_text(toml_doc(d))
    out = tmp_path / "r"
    proc = subprocess.Popen([sys.executable, "-m", "aliasing", "study", str(p), "-o", str(out), "-q", "--workers", "2"],
                            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    workers = []
    t0 = time.time()
    while time.time() - t0 < 60 and len(workers) < 2:
        workers = [c for c in _children(proc.pid) if "resource_tracker" not in " ".join(c.cmdline())]
        time.sleep(0.1)
    assert len(workers) >= 2, "the pool did not start"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    deadline = time.time() + 10
    alive = workers
    while alive and time.time() < deadline:
        alive = [w for w in alive if w.is_running() and w.status() != psutil.STATUS_ZOMBIE]
        time.sleep(0.1)
    for w in alive:
        w.kill()
    assert not alive, f"{len(alive)} workers outlived the killed study"
    # what a kill leaves half-written: atomic_path's temporaries; the next run removes them
    (out / "cells").mkdir(parents=True, exist_ok=True)
    for name in (".results.a1b2c3d4.parquet", ".study.x_y9zz12.json", "cells/.0123abcd.qwertyui.json"):
        (out / name).write_text("half")
    d["axes"]["distance"] = [2]
    p.write_text(toml_doc(d))
    assert main(["study", str(p), "-o", str(out), "-q", "--workers", "1"]) == 0
    left = [q.name for q in out.rglob(".*") if q.name not in (".lock",)]
    assert left == [], left


def test_a_scheduler_nobody_listens_on_fails_fast(tmp_path, capsys):
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    p = tmp_path / "s.toml"
    p.write_text(toml_doc(STUDY))
    t0 = time.perf_counter()
    rc, err = run_cli(["study", p, "-o", tmp_path / "r", "-q", "--scheduler", f"tcp://127.0.0.1:{port}"], capsys)
    assert rc == 2 and time.perf_counter() - t0 < 10
    one_line_error(err, "--scheduler", f"127.0.0.1:{port}")


# -- tracebacks where a one-line error belongs --------------------------------------------------------
STUDY_CASES = [
    ({"scene": 5}, "scene"), ({"axes": 5}, "axes"), ({"filters": [{"name": "aniso", "options": 5}]}, "filters[0].options"),
    ({"tolerances": "x"}, "tolerances"), ({"axes": {"distance": {"geometric": [1, math.nan, 3]}}}, "axes.distance"),
    ({"axes": {"distance": {"geometric": [1, 8, math.inf]}}}, "axes.distance"), ({"axes": {"distance": 5}}, "axes.distance"),
    ({"metrics": {"compute": "rmse"}}, "metrics.compute"), ({"metrics": {"compute": []}}, "metrics.compute"),
    ({"filters": ["reference"]}, "filters"), ({"filters": [{"name": ["ewa"]}]}, "filters[0].name"),
    ({"metrics": 5}, "metrics"), ({"metrics": {"compute": ["rmse"], "save_frames": "yes"}}, "metrics.save_frames"),
    ({"scene": {"plane_size": math.inf}}, "scene.plane_size"), ({"axes": {"checks": [100000]}}, "axes.checks"),
    ({"metrics": {"compute": ["rmse"], "flicker_frames": 10**9}}, "metrics.flicker_frames"),
]


@pytest.mark.parametrize("change, field", STUDY_CASES)
def test_study_files_of_the_wrong_type_give_one_line_naming_the_field(tmp_path, capsys, change, field):
    d = json.loads(json.dumps(STUDY))
    d.update(change)
    p = tmp_path / "s.toml"
    p.write_text(toml_doc(d))
    rc, err = run_cli(["study", p, "-o", tmp_path / "r", "-q", "--workers", "1"], capsys)
    assert rc == 2
    line = one_line_error(err, field)
    assert "unknown metric 'r'" not in line
    assert line.count(str(p)) <= 1  # the path once, never "x.toml: x.toml: ..."


SCENE_CASES = [
    ({"objects": [{"type": "plane", "uv1": [1e153, 1]}]}, "objects[0].uv1"),
    ({"objects": [{"type": "checker_plane", "repeats": 1e300}]}, "objects[0].repeats"),
    ({"textures": {"t": {"kind": "checker", "colors": [[1e300, 0, 0], [1, 1, 1]]}}}, "textures.t.colors"),
    ({"render": {"background": [1e308, 0, 0]}}, "render.background"),
    ({"textures": {"t": {"kind": "checker", "border": [1e308, 0, 0], "wrap": "border"}}}, "textures.t.border"),
    ({"objects": [{"type": "checker_plane", "texture": ["t"]}]}, "objects[0].texture"),
    ({"objects": [{"type": "cube", "subdivisions": 4096}]}, "objects[0].subdivisions"),
    ({"objects": [{"type": "sphere", "n_lon": 4096, "n_lat": 4096}]}, "objects[0].n_lon"),
    ({"objects": [{"type": "grid", "subdivisions": 1024, "translate": [0, 0, 3]}, {"type": "cube", "subdivisions": 800}]},
     "objects[1].subdivisions"),
    ({"objects": [{"type": "checker_plane", "distance": 1e300}]}, "objects[0].distance"),
    ({"textures": {"t": {"kind": "checker", "checks": 10**6}}}, "textures.t.checks"),
    ({"camera": {"resolution": [8, 8], "position": [1e300, 1e300, 1e300], "target": [0, 0, 1]}}, "camera.position"),
    ({"render": {"filter": "ewa", "options": {"max_aniso": 1e9}}}, "render.options"),
]


@pytest.mark.parametrize("change, field", SCENE_CASES)
def test_scenes_whose_values_would_overflow_are_refused_with_the_field(tmp_path, capsys, change, field):
    p = tmp_path / "s.toml"
    p.write_text(toml_doc(_scene(**change)))
    rc, err = run_cli(["render", p, "-o", tmp_path / "o.exr"], capsys)
    assert rc == 2, err
    line = one_line_error(err, field)
    assert line.count(str(p)) <= 1


def test_files_that_are_not_scenes(tmp_path, capsys):
    (tmp_path / "bad.toml").write_bytes(b"[camera]\nfov_y = 60 # \xff\xfe\n")
    rc, err = run_cli(["render", tmp_path / "bad.toml", "-o", tmp_path / "o.png"], capsys)
    assert rc == 2 and "UTF-8" in one_line_error(err)
    rc, err = run_cli(["study", tmp_path / "bad.toml"], capsys)
    assert rc == 2 and "UTF-8" in one_line_error(err)
    rc, err = run_cli(["render", tmp_path, "-o", tmp_path / "o.png"], capsys)
    assert rc == 2 and "is a folder" in one_line_error(err)
    p = tmp_path / "s.toml"
    p.write_text(toml_doc(_scene(render={"filter": "reference", "options": {"lod_rule": "reference"}})))
    rc, err = run_cli(["render", p, "-o", tmp_path / "o.png"], capsys)
    assert rc == 2 and "did you mean 'reference'" not in err


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory):
    """A finished one-cell study (shared by the results tests; copy before changing it)."""
    base = tmp_path_factory.mktemp("study")
    d = json.loads(json.dumps(STUDY))
    d["axes"]["obliquity"] = [0, 80]
    d["filters"] = [{"name": "bilinear"}, {"name": "trilinear"}]
    p = base / "s.toml"
    p.write_text(toml_doc(d))
    assert main(["study", str(p), "-o", str(base / "r"), "-q", "--workers", "1"]) == 0
    return base / "r", p


def _copy(src: Path, dst: Path) -> Path:
    import shutil

    shutil.copytree(src, dst)
    return dst


def test_every_writer_refuses_a_path_it_cannot_write(tmp_path, capsys, study_dir):
    scene = tmp_path / "s.toml"
    scene.write_text(toml_doc(_scene()))
    (tmp_path / "afile").write_text("x")
    (tmp_path / "adir.png").mkdir()
    (tmp_path / "adir.html").mkdir()
    (tmp_path / "adir.csv").mkdir()
    bad = {
        "png": [(tmp_path / "adir.png", "is a folder"), (tmp_path / "afile" / "o.png", "which is a file"),
                ("/proc/aliasing-test/o.png", "cannot create the folder")],
        "html": [(tmp_path / "adir.html", "is a folder"), (tmp_path / "afile" / "o.html", "which is a file"),
                 ("/proc/aliasing-test/o.html", "cannot create the folder")],
        "csv": [(tmp_path / "adir.csv", "is a folder"), (tmp_path / "afile" / "o.csv", "which is a file")],
    }
    for out, why in bad["png"]:
        for argv in (["render", scene, "-o", out], ["view", scene, "--screenshot", out]):
            rc, err = run_cli(argv, capsys)
            assert rc == 2, (argv, err)
            assert why in one_line_error(err), err
    for out, why in bad["html"]:
        for argv in (["report", study_dir[0], "-o", out], ["view", scene, "--html", out]):
            rc, err = run_cli(argv, capsys)
            assert rc == 2, (argv, err)
            assert why in one_line_error(err), err
    for out, why in bad["csv"]:
        rc, err = run_cli(["mappings", ROOT / "studies" / "mappings.toml", "-o", out], capsys)
        assert rc == 2 and why in one_line_error(err), err
    # a missing folder is created
    rc, err = run_cli(["render", scene, "-o", tmp_path / "new" / "deeper" / "o.png"], capsys)
    assert rc == 0 and (tmp_path / "new" / "deeper" / "o.png").is_file()


def test_corrupt_results_give_one_line(tmp_path, capsys, study_dir):
    r = _copy(study_dir[0], tmp_path / "r")
    (r / "study.json").write_text("{not json")
    rc, err = run_cli(["report", r, "-o", tmp_path / "o.html"], capsys)
    assert rc == 2 and "study.json" in one_line_error(err)
    rc, err = run_cli(["check", r, "--baseline", r / "results.csv"], capsys)
    assert rc == 2 and "study.json" in one_line_error(err)
    r2 = _copy(study_dir[0], tmp_path / "r2")
    df = pd.read_csv(r2 / "results.csv")
    for name, edit, expect in (
        ("strings", lambda d: d.assign(rmse=["abc"] + list(d["rmse"][1:])), "column rmse holds 'abc'"),
        ("dropped", lambda d: d.drop(columns=["distance"]), "distance"),
        ("header", lambda d: d.iloc[:0], "no cells"),
        ("reference", lambda d: d.assign(method="reference"), "only the reference"),
        ("nofilter", lambda d: d.drop(columns=["filter"]), "'filter'"),
    ):
        edit(df).to_csv(r2 / "results.csv", index=False)
        rc, err = run_cli(["report", r2, "-o", tmp_path / f"{name}.html"], capsys)
        assert rc == 2, (name, err)
        assert expect in one_line_error(err), (name, err)
    for content in ("", "a,b\n\"unclosed\n", b"\xff\xfe\x00garbage"):
        base = tmp_path / "b.csv"
        base.write_bytes(content if isinstance(content, bytes) else content.encode())
        rc, err = run_cli(["check", study_dir[0], "--baseline", base], capsys)
        assert rc == 2, err
        one_line_error(err, "b.csv")


def test_invalid_cell_files_are_recomputed_not_tabulated(tmp_path, capsys, study_dir):
    r = _copy(study_dir[0], tmp_path / "r")
    cells = sorted((r / "cells").glob("*.json"))
    good = json.loads(cells[1].read_text())
    cells[0].write_text("{}")
    cells[1].write_text(json.dumps({**good, "rmse": "abc"}))
    rc, err = run_cli(["study", study_dir[1], "-o", r, "-q", "--workers", "1"], capsys)
    assert rc == 0, err
    assert err.count("computing it again") == 2
    csv = pd.read_csv(r / "results.csv")
    pq = pd.read_parquet(r / "results.parquet")
    assert csv["rmse"].notna().all() and np.allclose(csv["rmse"], pq["rmse"]) and csv["rmse"].dtype == float


def test_check_refuses_to_pass_on_nothing(tmp_path, capsys, study_dir):
    r = study_dir[0]
    base = pd.read_csv(r / "results.csv")

    def check(df):
        p = tmp_path / "base.csv"
        df.to_csv(p, index=False)
        return run_cli(["check", r, "--baseline", p], capsys)

    rc, err = check(base)
    assert rc == 0 and "compared and held" in err
    for edit, expect in (
        (base.rename(columns={"rmse": "rmse_old", "aliasing_error": "ae", "blur": "b", "mean_lod": "l", "texels_per_pixel": "t"}),
         "in the results but not in the baseline"),
        (base.drop(columns=["rmse", "aliasing_error", "blur", "mean_lod", "texels_per_pixel"]), "no metric column in common"),
        (base.iloc[:0], "holds no cells"),
        (pd.concat([base, base.iloc[:1]]), "more than once"),
        (base.assign(distance=99.0), "missing cells (in the baseline, not in the results"),
    ):
        rc, err = check(edit)
        assert rc == 1, (expect, err)
        assert expect in err, (expect, err)
    # cells in the results only are listed; they fail with --strict
    rc, err = check(base.iloc[:1])
    assert rc == 0 and "extra cells (in the results, not in the baseline" in err, err
    rc, err = run_cli(["check", r, "--baseline", tmp_path / "base.csv", "--strict"], capsys)
    assert rc == 1 and "extra cells (--strict)" in err, err
    # results with no metric columns at all
    res = tmp_path / "res.csv"
    base.drop(columns=["rmse", "aliasing_error", "blur", "mean_lod", "texels_per_pixel"]).to_csv(res, index=False)
    rc, err = run_cli(["check", res, "--baseline", r / "results.csv"], capsys)
    assert rc == 1 and "not in the results" in err


def test_a_frame_with_no_covered_pixels_scores_nan_with_a_note(tmp_path, capsys):
    d = json.loads(json.dumps(STUDY))
    d["axes"]["obliquity"] = [90]  # edge-on: the plane covers no pixel
    d["metrics"]["compute"] = ["rmse", "aliasing_error", "blur", "psnr", "ssim", "moire"]
    p = tmp_path / "s.toml"
    p.write_text(toml_doc(d))
    rc, err = run_cli(["study", p, "-o", tmp_path / "r", "-q", "--workers", "1"], capsys)
    assert rc == 0, err
    row = pd.read_csv(tmp_path / "r" / "results.csv").iloc[0]
    assert row["pixels"] == 0
    for m in ("rmse", "aliasing_error", "blur", "psnr", "ssim", "moire"):
        assert np.isnan(row[m]), m
        assert f"{m}: NaN, no covered pixel" in row["notes"]


def test_a_failed_report_leaves_the_older_report_and_its_figures(tmp_path, monkeypatch, study_dir):
    from aliasing.report import figures, write_report

    out = tmp_path / "rep.html"
    figdir = tmp_path / "rep_figures"
    figdir.mkdir()
    (figdir / "old.png").write_bytes(b"old")
    out.write_text("old report")

    def boom(*a, **k):
        raise RuntimeError("a figure failed half-way")

    monkeypatch.setattr(figures, "heatmaps", boom)
    with pytest.raises(RuntimeError):
        write_report(study_dir[0], out)
    assert out.read_text() == "old report"
    assert [q.name for q in figdir.iterdir()] == ["old.png"]
    assert sorted(q.name for q in tmp_path.iterdir()) == ["rep.html", "rep_figures"]  # no temporaries left


# -- the fuzz test over scene and study files ------------------------------------------------------------
# small whole numbers (frames stay tiny), any float, and values past every limit
_num = st.one_of(st.integers(-3, 64), st.floats(allow_nan=True, allow_infinity=True),
                 st.sampled_from([0, 1, 2, 90, 1e300, -1e300, 1e-300, 100000, 2**40]))
_leaf = st.one_of(_num, st.text(st.characters(min_codepoint=32, max_codepoint=0x2FF), max_size=5), st.booleans(), st.sampled_from(["checker", "reference", "ewa", "rmse", "repeat", "border"]))
_wild = st.recursive(_leaf, lambda c: st.one_of(st.lists(c, max_size=4), st.dictionaries(st.sampled_from(["a", "name", "geometric"]), c, max_size=2)),
                     max_leaves=6)
_f = st.floats(-10, 10)
_v3, _v2 = st.lists(_f, min_size=3, max_size=3), st.lists(st.floats(0, 4), min_size=2, max_size=2)
_pos = st.floats(0.05, 100)
#: a value of the right type and near its range, per key (the fuzz mixes them with wild values so
#: that a good share of the files pass and render)
_GOOD = {
    "position": _v3, "target": st.just([0, 0, 1]), "up": _v3, "fov_y": st.floats(1, 179), "near": st.floats(1e-3, 1),
    "far": st.floats(10, 1e4), "resolution": st.lists(st.integers(1, 16), min_size=2, max_size=2),
    "projection": st.sampled_from(["perspective", "orthographic"]), "ortho_height": _pos, "kind": st.just("checker"),
    "size": st.integers(1, 64), "checks": st.integers(1, 16), "colors": st.lists(st.lists(st.floats(0, 1), min_size=3, max_size=3), min_size=2, max_size=2),
    "encoding": st.sampled_from(["linear", "srgb"]), "wrap": st.sampled_from(["repeat", "mirror", "clamp", "border"]),
    "border": st.lists(st.floats(0, 1), min_size=3, max_size=3), "repeats": _pos, "distance": _pos, "obliquity": st.floats(0, 90),
    "rotation": st.floats(-360, 360), "subdivisions": st.integers(1, 8), "width": _pos, "height": _pos, "translate": _v3,
    "rotate": _v3, "uv0": _v2, "uv1": _v2, "n_lon": st.integers(3, 16), "n_lat": st.integers(2, 16), "radius": _pos,
    "filter": st.sampled_from(["point", "bilinear", "trilinear", "ewa", "aniso", "rip", "sat", "reference"]),
    "interpolation": st.sampled_from(["perspective", "affine"]), "background": st.lists(st.floats(0, 1), min_size=3, max_size=3),
    "options": st.fixed_dictionaries({}, optional={"lod_bias": st.floats(-1e3, 1e3), "min_lod": st.floats(-20, 0),
                                                   "max_aniso": st.floats(1, 64), "lod_rule": st.sampled_from(["gl", "major", "vulkan"])}),
    "fov": _pos, "plane_size": _pos, "texture_size": st.lists(st.integers(1, 32), min_size=1, max_size=2),
    "interpolation_axis": st.just(["perspective", "affine"]), "compute": st.lists(st.sampled_from(["rmse", "blur", "psnr", "ssim", "moire", "aliasing_error"]),
                                                                                   min_size=1, max_size=3, unique=True),
    "flicker_frames": st.integers(2, 3), "save_frames": st.booleans(), "rmse": st.floats(0, 1), "blur": st.floats(0, 1),
}


def _value(key):
    good = _GOOD.get(key, _wild)
    return st.one_of(*[good] * 7, _wild)


_SCENE_KEYS = {
    "camera": ["position", "target", "up", "fov_y", "resolution", "near", "far", "projection", "ortho_height"],
    "textures.t": ["kind", "size", "checks", "colors", "encoding", "wrap", "border"],
    "objects": ["type", "size", "repeats", "distance", "obliquity", "rotation", "subdivisions", "positions", "uvs", "triangles",
                "width", "height", "translate", "rotate", "texture", "uv0", "uv1", "n_lon", "n_lat", "radius"],
    "render": ["filter", "interpolation", "background", "options"],
}
_STUDY_KEYS = {
    "scene": ["fov_y", "plane_size", "repeats"],
    "axes": ["distance", "obliquity", "rotation", "texture_size", "checks", "resolution", "subdivisions", "interpolation"],
    "metrics": ["compute", "flicker_frames", "repeats", "save_frames"],
    "tolerances": ["rmse", "blur"],
}


@st.composite
def scene_files(draw):
    d = _scene(render={"filter": draw(st.sampled_from(["bilinear", "trilinear", "ewa", "aniso", "reference", "point"]))})
    kind = draw(st.sampled_from(["checker_plane", "grid", "plane", "cube", "sphere", "mesh"]))
    if kind != "checker_plane":
        d["objects"][0] = {"type": kind, "translate": [0, 0, 3]}
    if kind == "mesh":
        d["objects"][0].update(positions=[[0, 0, 2], [1, 0, 2], [0, 1, 2]], uvs=[[0, 0], [1, 0], [0, 1]], triangles=[[0, 1, 2]])
    from aliasing.scene import _OBJ_KEYS

    for section, keys in _SCENE_KEYS.items():
        if section == "objects" and draw(st.integers(0, 7)) < 7:  # mostly the keys of the drawn type
            keys = [k for k in _OBJ_KEYS[kind] if k not in ("type", "texture", "positions", "uvs", "triangles")] or keys
        for key in draw(st.lists(st.sampled_from(keys), max_size=3, unique=True)):
            value = draw(_value(key))
            if section == "objects":
                d["objects"][0][key] = value
            elif section == "textures.t":
                d["textures"]["t"][key] = value
            else:
                d.setdefault(section, {})[key] = value
    if draw(st.integers(0, 7)) == 7:  # a whole section of the wrong type
        d[draw(st.sampled_from(["camera", "render", "textures", "objects"]))] = draw(_leaf)
    return d


@st.composite
def study_files(draw):
    d = json.loads(json.dumps(STUDY))
    for section, keys in _STUDY_KEYS.items():
        for key in draw(st.lists(st.sampled_from(keys), max_size=2, unique=True)):
            good = {"axes": {"texture_size": _GOOD["texture_size"], "checks": st.lists(st.integers(1, 16), min_size=1, max_size=2),
                             "resolution": st.lists(st.integers(4, 12), min_size=1, max_size=2),
                             "interpolation": _GOOD["interpolation_axis"], "subdivisions": st.lists(st.integers(1, 4), min_size=1, max_size=2),
                             "distance": st.lists(_pos, min_size=1, max_size=2), "obliquity": st.lists(st.floats(0, 90), min_size=1, max_size=2),
                             "rotation": st.lists(st.floats(-90, 90), min_size=1, max_size=2)},
                    "scene": {"fov_y": _GOOD["fov_y"], "plane_size": _pos, "repeats": _pos}}.get(section, {}).get(key, _GOOD.get(key, _wild))
            d.setdefault(section, {})[key] = draw(st.one_of(*[good] * 7, _wild))
    if draw(st.integers(0, 7)) == 7:
        d[draw(st.sampled_from(["scene", "axes", "filters", "metrics", "tolerances"]))] = draw(_wild)
    return d


FIELDS = ("camera", "textures", "objects", "render", "texture", "resolution", "scene", "axes", "filters", "metrics", "tolerances",
          "TOML", "options")


def _fuzz_one(tmp_path, capsys, argv_of, doc):
    p = tmp_path / "f.toml"
    p.write_text(toml_doc(doc))
    rc, err = run_cli(argv_of(p), capsys)
    assert "Traceback" not in err
    assert rc in (0, 2), (rc, err, doc)
    event(f"exit {rc}")
    if rc == 2:
        line = one_line_error(err)
        assert any(f in line for f in FIELDS), line
    return rc


@settings(max_examples=600, **FAST)
@given(doc=scene_files())
def test_fuzzed_scene_files_exit_0_with_finite_frames_or_2_with_one_line(tmp_path, capsys, doc):
    from aliasing.texture import read_image

    out = tmp_path / "o.exr"
    if out.exists():
        out.unlink()
    rc = _fuzz_one(tmp_path, capsys, lambda p: ["render", p, "-o", out], doc)
    if rc == 0:
        assert np.all(np.isfinite(read_image(out)[0]))


@settings(max_examples=150, **FAST)
@given(doc=study_files())
def test_fuzzed_study_files_exit_0_with_finite_results_or_2_with_one_line(tmp_path, capsys, doc):
    import shutil

    out = tmp_path / "r"
    shutil.rmtree(out, ignore_errors=True)
    rc = _fuzz_one(tmp_path, capsys, lambda p: ["study", p, "-o", out, "-q", "--workers", "1"], doc)
    if rc == 0:
        df = pd.read_csv(out / "results.csv")
        assert len(df) and np.all(np.isfinite(df["time_shade_s"]))
