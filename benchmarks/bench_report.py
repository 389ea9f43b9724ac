"""How long `aliasing report` takes on a results table the size of studies/full.toml's.

The full study takes hours, so its table is stood in for by the default study's rows copied over
the full study's axes (each full scenario takes the rows of the default scenario nearest to it):
the report's cost depends on the number of rows and axis values, not on what the numbers are.
Run: ``python benchmarks/bench_report.py`` after the README's main job (needs results/default).
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from aliasing.report import write_report
from aliasing.study.spec import load_study

ROOT = Path(__file__).resolve().parents[1]


def main():
    src = ROOT / "results" / "default"
    if not (src / "results.csv").exists():
        sys.exit("run the README's main job first (results/default)")
    base = pd.read_csv(src / "results.csv")
    full = load_study(ROOT / "studies" / "full.toml")
    rows = []
    for sc in full.scenarios():
        near = base.iloc[(np.abs(base["obliquity"] - sc["obliquity"]) + np.abs(np.log(base["distance"] / sc["distance"]))).argsort()[: base["filter"].nunique()]]
        for _, r in near.iterrows():
            rows.append({**r.to_dict(), **sc})
    df = pd.DataFrame(rows)
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp) / "full"
        d.mkdir()
        df.to_csv(d / "results.csv", index=False)
        study = json.loads((src / "study.json").read_text())
        study["name"] = "full (stand-in table)"
        study["axes"] = full.axes
        (d / "study.json").write_text(json.dumps(study))
        t0 = time.perf_counter()
        write_report(d, Path(tmp) / "full.html")
        dt = time.perf_counter() - t0
    print(f"report of a {len(df)}-row table ({len(full.scenarios())} scenarios, the size of studies/full.toml's): {dt:.1f} s (target: under 60 s)")


if __name__ == "__main__":
    main()
