"""Time the effect planner saves on the default study: the planned run against the full path
(every effect forced on), one worker each, in the same run. Run: ``python benchmarks/bench_plan.py``."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from aliasing.study.runner import run_study
from aliasing.study.spec import load_study

ROOT = Path(__file__).resolve().parents[1]


def frames():
    """Single 512^2 renders of the example scene, each on a fresh texture (so pyramids and tables
    are built inside the timed frame, as in a one-off `aliasing render`), planned against full."""
    import tomllib

    from aliasing.plan import Plan
    from aliasing.render import render
    from aliasing.scene import parse_scene

    data = tomllib.loads((ROOT / "studies" / "oblique_plane.toml").read_text())
    print("512^2 frames of the example scene, fresh texture each time (best of 3):")
    for name in ("point", "bilinear", "trilinear", "rip", "ewa"):
        best = {}
        for label, plan in (("planned", None), ("full", Plan.full())):
            t = []
            for _ in range(4):
                scene = parse_scene(data, base=ROOT / "studies")
                t0 = time.perf_counter()
                render(scene, filter_name=name, plan=plan)
                t.append(time.perf_counter() - t0)
            best[label] = min(t[1:])
        print(f"  {name:10s} planned {best['planned'] * 1e3:7.1f} ms   full path {best['full'] * 1e3:7.1f} ms   "
              f"saved {100 * (1 - best['planned'] / best['full']):3.0f}%")


def main():
    study = load_study(ROOT / "studies" / "default.toml")
    times = {}
    with tempfile.TemporaryDirectory() as tmp:
        run_study(study, Path(tmp) / "warm", workers=1, progress=False)  # compile and warm caches
        for label, full in (("planned", False), ("full path", True)):
            t0 = time.perf_counter()
            run_study(study, Path(tmp) / label.replace(" ", "_"), workers=1, progress=False, full=full)
            times[label] = time.perf_counter() - t0
    print(f"default study, 1 worker: planned {times['planned']:.1f} s, full path {times['full path']:.1f} s, "
          f"saved {100 * (1 - times['planned'] / times['full path']):.0f}% ({times['full path'] / times['planned']:.2f}x)")


if __name__ == "__main__":
    frames()
    main()
