"""Reading a results table: regression checks, the Pareto front of error against time, and cost growth."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from aliasing.study.spec import AXES

__all__ = ["check_regression", "pareto_front", "pareto_table", "fit_exponent", "cost_growth", "DEFAULT_TOLERANCE"]

#: Tolerance for a metric the study file names none for (absolute).
DEFAULT_TOLERANCE = 1e-9
_CHECKED = ("aliasing_error", "moire", "blur", "rmse", "psnr", "ssim", "delta_e", "flicker", "mean_lod", "texels_per_pixel")


def _key_cols(df):
    return [c for c in list(AXES) + ["filter"] if c in df.columns]


def check_regression(results, baseline, tolerances: dict) -> list[str]:
    """Messages for every (cell, metric) that moved beyond its tolerance, and for cells missing
    from the results; empty when the results hold the baseline."""
    keys = _key_cols(baseline)
    merged = baseline.merge(results, on=keys, how="left", suffixes=("_base", ""), indicator=True)
    problems = []
    for _, row in merged.iterrows():
        where = ", ".join(f"{k}={row[k]}" for k in keys)
        if row["_merge"] != "both":
            problems.append(f"{where}: cell missing from the results")
            continue
        for metric in _CHECKED:
            if f"{metric}_base" not in merged.columns or metric not in merged.columns:
                continue
            a, b = row[metric], row[f"{metric}_base"]
            if np.isnan(a) and np.isnan(b) or a == b:
                continue
            tol = tolerances.get(metric, DEFAULT_TOLERANCE)
            if not abs(a - b) <= tol:
                problems.append(f"{where}: {metric} moved from {b:.6g} to {a:.6g} (|change| {abs(a - b):.3g} > tolerance {tol:.3g})")
    return problems


def pareto_front(errors, times) -> np.ndarray:
    """Indices of the points not dominated in (error, time), both to be minimised, by time."""
    errors, times = np.asarray(errors, float), np.asarray(times, float)
    order = np.lexsort((errors, times))
    front, best = [], np.inf
    for i in order:
        if errors[i] < best:
            front.append(i)
            best = errors[i]
    return np.asarray(front, dtype=int)


def pareto_table(df, error: str = "rmse", time: str = "time_shade_s"):
    """Per scenario, the filters on the Pareto front of ``error`` against ``time``: a DataFrame
    with the scenario columns, filter, error, time and ``on_front``."""
    import pandas as pd

    scen = [c for c in AXES if c in df.columns]
    rows = []
    for _, g in df[df["method"] != "reference"].groupby(scen):
        idx = set(pareto_front(g[error].to_numpy(), g[time].to_numpy()).tolist())
        for k, (_, r) in enumerate(g.iterrows()):
            rows.append({**{c: r[c] for c in scen}, "filter": r["filter"], error: r[error], time: r[time], "on_front": k in idx})
    return pd.DataFrame(rows)


def fit_exponent(x, t) -> float:
    """Least-squares slope of log t against log x: t ~ x^p."""
    x, t = np.asarray(x, float), np.asarray(t, float)
    return float(np.polyfit(np.log(x), np.log(t), 1)[0])


def load_tolerances(results_dir) -> dict:
    p = Path(results_dir) / "study.json"
    if not p.is_file():
        return {}
    return json.loads(p.read_text()).get("tolerances", {})


def cost_growth(df, axis: str, time: str = "time_frame_s") -> dict:
    """Per filter, the exponent p of time ~ axis^p fitted over the axis' values, the other axes
    held at their smallest values; {} when the axis has a single value."""
    if axis not in df.columns or df[axis].nunique() < 2:
        return {}
    sel = df["method"] != "reference"
    for other in AXES:
        if other != axis and other in df.columns:
            sel &= df[other] == df[other].min()
    out = {}
    for name, g in df[sel].groupby("filter"):
        m = g.groupby(axis)[time].mean()
        out[name] = fit_exponent(m.index.to_numpy(float), m.to_numpy(float))
    return out
