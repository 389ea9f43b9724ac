"""A slice of a large study, timed end to end, extrapolated to the whole study.

Run: ``python benchmarks/bench_study_slice.py [STUDY.toml] [--every N] [--workers W]`` (default
studies/full.toml, every 28th scenario: 32 of its 896, spread over every axis; 2 workers).

The slice runs through `aliasing.study.runner.run_study` exactly as ``aliasing study`` would
(kernels compiled first, then the scenarios on W processes, every cell and metric, the flicker
frames), into a fresh directory; the whole study's time is the slice's times n_scenarios / n_slice
(the slice's scenarios are a regular stride through the product of the axes, so every axis value
appears in it in the same proportion as in the study). The machine's load average is printed
before and after: other processes on a shared machine slow the run down, and the estimate with it.
Also prints the slice's share of reference time (the ``time_reference_s`` of the scenarios' base
frames times the reference frames a scenario makes) against the shading of the other methods.
"""

from __future__ import annotations

import argparse
import functools
import os
import tempfile
import time
from pathlib import Path

from aliasing.study.runner import run_study
from aliasing.study.spec import load_study

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("study", nargs="?", default=str(ROOT / "studies" / "full.toml"))
    ap.add_argument("--every", type=int, default=28)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    study = load_study(Path(args.study))
    picked = study.scenarios()[:: args.every]
    n_all = study.n_scenarios
    # the runner lists scenarios through this (a picklable callable: the study goes to the workers)
    object.__setattr__(study, "iter_scenarios", functools.partial(iter, tuple(picked)))
    with tempfile.TemporaryDirectory() as tmp:
        # compile (or load) the kernels in a throw-away run of one scenario, so the timed run
        # measures what a warm machine spends (the first-run compile is benchmarks/bench_first_run.py's)
        object.__setattr__(study, "iter_scenarios", functools.partial(iter, tuple(picked[:1])))
        run_study(study, Path(tmp) / "warm", workers=args.workers, progress=False, yes=True)
        object.__setattr__(study, "iter_scenarios", functools.partial(iter, tuple(picked)))
        load0 = os.getloadavg()[0]
        t0 = time.perf_counter()
        table = run_study(study, Path(tmp) / "slice", workers=args.workers, progress=False, yes=True)
        wall = time.perf_counter() - t0
        load1 = os.getloadavg()[0]
    per = wall / len(picked)
    frames = study.flicker_frames if "flicker" in study.metrics else 1
    ref = table.drop_duplicates(subset=[c for c in study.axes]).time_reference_s.sum() * frames
    shade = (table[table.method != "reference"].time_shade_s.sum()) * (study.repeats + 1 + frames)
    print(f"{Path(args.study).name}: {len(picked)} of {n_all} scenarios ({len(study.filters)} methods, flicker over {frames} frames) "
          f"on {args.workers} workers in {wall:.1f} s ({per:.2f} s per scenario); load average {load0:.2f} before, {load1:.2f} after, "
          f"on {os.cpu_count()} cores")
    print(f"  the whole study, extrapolated: {per * n_all:.0f} s = {per * n_all / 60:.1f} min")
    print(f"  in the slice, about {ref:.1f} s of reference frames ({frames} per scenario) against {shade:.1f} s of the other methods' "
          f"shading (their repeats, diagnostics and flicker frames); summed over processes")


if __name__ == "__main__":
    main()
