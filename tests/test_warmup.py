"""Timings exclude compilation: the compile step, the per-worker warm-up and the guard around
the one-shot reference timing (aliasing.study.warmup, aliasing.study.cells)."""

import json
import os
import shutil
import subprocess
import sys

import numpy as np
from numba import njit

from aliasing.jit import compile_log
from aliasing.study import warmup
from aliasing.study.cells import _timed_once
from aliasing.study.runner import load_results, run_study
from aliasing.study.spec import load_study, parse_study


def _study():
    return parse_study({
        "axes": {"distance": [3.0], "obliquity": [0.0, 75.0], "texture_size": [64], "checks": [8], "resolution": [64]},
        "filters": [{"name": "trilinear"}, {"name": "ewa"}, {"name": "reference"}],
        "metrics": {"compute": ["aliasing_error", "rmse", "flicker"], "repeats": 2, "flicker_frames": 2},
    }, name="warm")


def test_timed_once_does_not_time_a_compilation():
    @njit  # a new function: its first call compiles (tens of milliseconds), later calls take microseconds
    def f(x):
        return x.sum() * 2.0

    x = np.arange(10.0)
    log = compile_log()
    n = len(log.compiled)
    out, dt = _timed_once(lambda: f(x))
    assert out == 90.0
    assert len(log.compiled) > n, "the first call compiled (the guard was exercised)"
    assert dt < 0.01, f"recorded {dt:.4f} s: the compilation was timed"


def test_units_cover_each_method_once():
    groups = warmup.units_for(_study())
    names = [n for g in groups for n in g]
    assert sorted(names) == sorted({"trilinear", "ewa", "reference"}) and len(names) == len(set(names))


def test_first_cell_of_a_fresh_worker_is_timed_like_the_same_cell_again(tmp_path):
    # A first run as a new user has it: a fresh process with an empty numba cache, two worker
    # processes (each scenario's cells are a worker's first timed work). rip and sat share the
    # renderer's gather/scatter path from different compile groups: a kernel both groups compiled
    # (scatter_rows once was) shows up as compiled twice. Run again warm, in this
    # process, the same cells must record times of the same order. Before the compile step the
    # first run recorded 9 s of compilation as the reference's time of a 10-90 ms frame.
    study_file = tmp_path / "s.toml"
    study_file.write_text(STUDY)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba-cache")}
    proc = subprocess.run([sys.executable, "-m", "aliasing", "study", str(study_file), "-o", str(tmp_path / "a"), "--workers", "2"],
                          capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    compiled = json.loads((tmp_path / "a" / "compile.json").read_text())
    ours = [c for c in compiled["step"] if c.startswith("aliasing.")]
    assert ours, "the cache was not empty: nothing was compiled, so nothing was tested"
    assert len(ours) == len(set(ours)), "a kernel was compiled twice in the compile step"
    assert compiled["workers"] == [], f"the workers still compiled {compiled['workers']}: a gap in warmup.units_for"
    first = load_results(tmp_path / "a")
    shutil.rmtree(tmp_path / "a" / "cells")
    again = run_study(load_study(study_file), tmp_path / "a", workers=1, progress=False)
    key = ["obliquity", "filter"]
    a, b = first.sort_values(key).reset_index(drop=True), again.sort_values(key).reset_index(drop=True)
    for col in ("time_reference_s", "time_shade_s", "time_raster_s"):
        # compiling a kernel takes seconds, loading it from the cache 0.1-1 s; the frames here 0.1-20 ms
        ratio = np.maximum(a[col], b[col]) / np.maximum(np.minimum(a[col], b[col]), 1e-4)
        assert (ratio < 8).all(), f"{col}: first {a[col].tolist()} vs again {b[col].tolist()}"


STUDY = """
[axes]
distance = [3.0]
obliquity = [0.0, 75.0]
texture_size = [64]
checks = [8]
resolution = [64]

[[filters]]
name = "point"
[[filters]]
name = "rip"
[[filters]]
name = "sat"
[[filters]]
name = "reference"

[metrics]
compute = ["aliasing_error", "rmse", "flicker"]
repeats = 2
flicker_frames = 2
"""
