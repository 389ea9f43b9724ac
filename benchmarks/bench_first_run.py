"""First run against later runs: the README's main job (the default study and its report) with an
empty numba cache, as a new user runs it, and again with the cache that run left.

Run: ``python benchmarks/bench_first_run.py [--runs N]``. Each run is a fresh process
(``aliasing study studies/default.toml -o TMP --report TMP/default.html``) into a fresh results
directory; the cold run gets a fresh ``NUMBA_CACHE_DIR``. It prints the wall time of both, the time
the compile step took, what the workers still had to compile (should be nothing) and whether any
of the project's kernels was compiled twice (should be none), and the largest reference time the
cold run recorded against the warm run's (compilation must not leak into the table).
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]


def main_job(results: Path, cache: Path) -> float:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    cmd = [sys.executable, "-m", "aliasing", "study", str(ROOT / "studies" / "default.toml"), "-o", str(results),
           "--report", str(results / "default.html")]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    dt = time.perf_counter() - t0
    if proc.returncode != 0:
        sys.exit(f"main job failed ({proc.returncode}): {proc.stderr[-2000:]}")
    if "no 3D footprint views" in proc.stderr:
        print("  warning: the report has no 3D views here:", proc.stderr.split("no 3D footprint views:")[1].splitlines()[0])
    return dt


UNIT = r"""
import json, sys
from aliasing.jit import compile_log
from aliasing.study import warmup
from aliasing.study.spec import load_study
study = load_study(sys.argv[1])
log = compile_log()
if sys.argv[2] == "prepare":
    warmup.prepare(study)
else:
    warmup.compile_unit(study, tuple(sys.argv[2].split(",")))
print(json.dumps([c for c in log.compiled if c.startswith("aliasing.")]))
"""


def isolated_units(study_path: Path) -> None:
    """Each compile group alone, on a copy of the cache the parent's step left: a kernel two
    groups both compile (shared, but not compiled by the parent) shows up in both, whatever
    the order the pool would have run them in."""
    import shutil

    from aliasing.study import warmup
    from aliasing.study.spec import load_study

    tmp = Path(tempfile.mkdtemp(prefix="first-run-units-"))
    base = tmp / "prepared"

    def run(what, cache):
        env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
        out = subprocess.run([sys.executable, "-c", UNIT, str(study_path), what], capture_output=True, text=True, env=env)
        if out.returncode != 0:
            sys.exit(f"{what} failed: {out.stderr[-2000:]}")
        return json.loads(out.stdout.strip().splitlines()[-1])

    run("prepare", base)
    seen = collections.defaultdict(list)
    for unit in warmup.units_for(load_study(study_path)):
        cache = tmp / "-".join(unit)
        shutil.copytree(base, cache)
        for name in run(",".join(unit), cache):
            seen[name].append("+".join(unit))
    shared = {k: v for k, v in seen.items() if len(v) > 1}
    print(f"compile groups in isolation: {len(seen)} kernels, {len(shared)} compiled by more than one group"
          + "".join(f"\n  {k[:100]}: {', '.join(v)}" for k, v in shared.items()))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1, help="cold/warm pairs to time (default 1)")
    ap.add_argument("--isolate", action="store_true", help="also compile each group alone and list kernels two groups share")
    args = ap.parse_args(argv)
    if args.isolate:
        isolated_units(ROOT / "studies" / "default.toml")
    for k in range(args.runs):
        tmp = Path(tempfile.mkdtemp(prefix="first-run-"))
        cache = tmp / "numba-cache"
        cold = main_job(tmp / "cold", cache)
        warm = main_job(tmp / "warm", cache)
        compiled = json.loads((tmp / "cold" / "compile.json").read_text())
        ours = [c for c in compiled["step"] if c.startswith("aliasing.")]
        twice = [c for c, n in collections.Counter(ours).items() if n > 1]
        a = pd.read_csv(tmp / "cold" / "results.csv").set_index("cell")
        b = pd.read_csv(tmp / "warm" / "results.csv").set_index("cell").loc[a.index]
        print(f"run {k + 1}: main job cold (empty numba cache) {cold:.1f} s, warm {warm:.1f} s; "
              f"{len(ours)} kernels compiled in the compile step, {len(twice)} twice, "
              f"{len(compiled['workers'])} still compiled by workers")
        for col in ("time_reference_s", "time_shade_s"):
            print(f"  {col}: cold run max {a[col].max() * 1e3:.1f} ms, warm run max {b[col].max() * 1e3:.1f} ms, "
                  f"largest cold/warm ratio per cell {(a[col] / b[col]).max():.2f}")


if __name__ == "__main__":
    main()
