"""The reference's cost per scenario, in trilinear frames of the same scenario (issue 17: at most
10). Run: ``python benchmarks/bench_reference.py [STUDY.toml] [--every N]``.

For each scenario of the study (default studies/default.toml): the reference frame's time
(`render(..., filter_name="reference")` on the scenario's fragments, as the study times it) and a
trilinear frame's (rasterization and shading, as the study's ``time_frame_s``), best of 3 each, in
the same process; the ratio is the number the issue bounds. The machine's load average is printed
too: other processes on a shared machine slow both alike, so the ratio moves less than the times.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from aliasing.study.cells import scenario_fragments, _frame, _raster_kw
from aliasing.study.spec import FilterSpec, load_study
from aliasing.raster import rasterize

ROOT = Path(__file__).resolve().parents[1]


def _best(fn, n=3):
    fn()  # warm (numba loads or compiles here, never in a timed call)
    t = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        t.append(time.perf_counter() - t0)
    return min(t)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("study", nargs="?", default=str(ROOT / "studies" / "default.toml"))
    ap.add_argument("--every", type=int, default=1, help="time every N-th scenario only (a slice of a large study)")
    args = ap.parse_args(argv)
    study = load_study(Path(args.study))
    tri = FilterSpec("trilinear")
    ratios = []
    print(f"{Path(args.study).name}: load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores at the start")
    print(f"{'distance':>8s} {'obliq':>5s} {'rot':>4s} {'tex':>5s} {'checks':>6s} {'res':>4s}  {'reference':>10s} {'trilinear':>10s}  ratio  fallback px  bound")
    for scenario in study.scenarios()[:: args.every]:
        scene, frags, plan = scenario_fragments(study, scenario)
        kw = _raster_kw(plan, scenario)
        meshes = [scene.objects[0].mesh]
        t_ref = _best(lambda: _frame(scene, None, frags))
        t_tri = _best(lambda: (rasterize(meshes, scene.camera, **kw), _frame(scene, tri, frags)))
        frame = _frame(scene, None, frags)
        fb = frame.counters.get("reference_fallback_pixels", 0)
        bound = frame.counters.get("reference_error_bound", 0.0)
        ratios.append(t_ref / t_tri)
        print(f"{scenario['distance']:8.3g} {scenario['obliquity']:5.0f} {scenario.get('rotation', 0):4.0f} {scenario['texture_size']:5d} "
              f"{scenario['checks']:6d} {scenario['resolution']:4d}  {t_ref * 1e3:8.2f}ms {t_tri * 1e3:8.2f}ms  {t_ref / t_tri:5.1f}  "
              f"{fb:11d}  {bound:.1e}")
    r = np.array(ratios)
    print(f"reference / trilinear frame: median {np.median(r):.1f}, max {r.max():.1f} over {len(r)} scenarios "
          f"(load average {os.getloadavg()[0]:.2f} at the end)")


if __name__ == "__main__":
    main()
