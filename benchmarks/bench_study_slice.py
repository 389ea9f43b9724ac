"""A slice of a large study, timed end to end, extrapolated to the whole study.

Run: ``python benchmarks/bench_study_slice.py [STUDY.toml] [--every N] [--workers W]`` (default
studies/full.toml, every 28th scenario: 32 of its 896, spread over every axis; 2 workers).

The slice runs through `aliasing.study.runner.run_study` exactly as ``aliasing study`` would
(kernels compiled first, then the scenarios on W processes, every cell and metric, the flicker
frames), into a fresh directory; so do its first 2 scenarios alone, which gives a run's fixed
cost (workers started and warmed, the table written). The whole study's time is that fixed cost
plus n_scenarios times the slice's time per scenario (the slice's scenarios are a regular stride
through the product of the axes, so every axis value appears in it in the same proportion as in
the study). The machine's load average is printed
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
    ap.add_argument("--cpu", action="store_true", help="also run the slice in this process on one thread and sum its CPU time "
                                                       "(what an idle machine would take, whatever the load now)")
    args = ap.parse_args(argv)
    study = load_study(Path(args.study))
    picked = study.scenarios()[:: args.every]
    n_all = study.n_scenarios
    # the runner lists scenarios through this (a picklable callable: the study goes to the workers)
    object.__setattr__(study, "iter_scenarios", functools.partial(iter, tuple(picked)))
    with tempfile.TemporaryDirectory() as tmp:
        # compile (or load) the kernels in a throw-away run of one scenario, so the timed runs
        # measure what a warm machine spends (the first-run compile is benchmarks/bench_first_run.py's)
        object.__setattr__(study, "iter_scenarios", functools.partial(iter, tuple(picked[:1])))
        run_study(study, Path(tmp) / "warm", workers=args.workers, progress=False, yes=True)
        # a run's fixed cost (starting the workers, warming them, writing the table) from a run of
        # the slice's first 2 scenarios, so that only the per-scenario part is extrapolated
        object.__setattr__(study, "iter_scenarios", functools.partial(iter, tuple(picked[:2])))
        t0 = time.perf_counter()
        run_study(study, Path(tmp) / "small", workers=args.workers, progress=False, yes=True)
        small = time.perf_counter() - t0
        object.__setattr__(study, "iter_scenarios", functools.partial(iter, tuple(picked)))
        load0 = os.getloadavg()[0]
        t0 = time.perf_counter()
        table = run_study(study, Path(tmp) / "slice", workers=args.workers, progress=False, yes=True)
        wall = time.perf_counter() - t0
        load1 = os.getloadavg()[0]
    per = (wall - small) / (len(picked) - 2)
    fixed = max(0.0, small - 2 * per)
    frames = study.flicker_frames if "flicker" in study.metrics else 1
    ref = table.drop_duplicates(subset=[c for c in study.axes]).time_reference_s.sum() * frames
    shade = (table[table.method != "reference"].time_shade_s.sum()) * (study.repeats + 1 + frames)
    print(f"{Path(args.study).name}: {len(picked)} of {n_all} scenarios ({len(study.filters)} methods, flicker over {frames} frames) "
          f"on {args.workers} workers in {wall:.1f} s, 2 of them in {small:.1f} s: {per:.2f} s per scenario and {fixed:.1f} s "
          f"fixed; load average {load0:.2f} before, {load1:.2f} after (the workers' own load included), on {os.cpu_count()} cores")
    print(f"  the whole study, extrapolated: {fixed:.0f} s + {n_all} x {per:.2f} s = {fixed + per * n_all:.0f} s = "
          f"{(fixed + per * n_all) / 60:.1f} min")
    if args.cpu:
        import numba

        from aliasing.study.cells import run_scenario
        from aliasing.study.warmup import ensure_warm

        numba.set_num_threads(1)
        ensure_warm(study)
        c0 = time.process_time()
        for sc in picked:
            run_scenario(study, sc, study.filters)
        cpu = (time.process_time() - c0) / len(picked)
        print(f"  CPU time, one thread in one process: {cpu:.2f} s per scenario; on {args.workers} idle cores the whole study "
              f"would take about {fixed:.0f} s + {n_all} x {cpu:.2f} / {args.workers} s = {(fixed + n_all * cpu / args.workers) / 60:.1f} min")
    print(f"  in the slice, about {ref:.1f} s of reference frames ({frames} per scenario) against {shade:.1f} s of the other methods' "
          f"shading (their repeats, diagnostics and flicker frames); summed over processes")


if __name__ == "__main__":
    main()
