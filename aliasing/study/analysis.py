"""Reading a results table: regression checks, the Pareto front of error against time, and cost growth."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from aliasing.metrics import METRICS, metric_column, metric_names
from aliasing.pixel_sets import DEFAULT_PIXEL_SET, PIXEL_SETS
from aliasing.study.spec import AXES

__all__ = ["check_regression", "pareto_front", "pareto_table", "fit_exponent", "cost_growth", "DEFAULT_TOLERANCE"]

#: Tolerance for a metric the study file names none for (absolute).
DEFAULT_TOLERANCE = 1e-9
#: What `check_regression` compares: every registered metric and the per-cell diagnostics.
_CHECKED = (tuple(metric_names()) + ("mean_lod", "texels_per_pixel")
            + tuple(metric_column(m, p) for p in PIXEL_SETS if p != DEFAULT_PIXEL_SET for m in METRICS if METRICS[m].per_pixel_set))
#: A suffixed column (rmse_edges) takes its own tolerance, else its metric's.
_BASE = {metric_column(m, p): m for p in PIXEL_SETS for m in METRICS}


def _key_cols(df):
    return [c for c in list(AXES) + ["filter"] if c in df.columns]


def check_regression(results, baseline, tolerances: dict) -> list[str]:
    """Messages for every (cell, metric) that moved beyond its tolerance, and for everything that
    makes the comparison incomplete; empty only when at least one metric of every baseline cell
    was compared and held.

    Incomplete: a baseline with no rows, no filter column or duplicated cells; results with
    duplicated cells; a key column of the baseline the results lack; a metric column on one side
    only (renamed or dropped); no metric column in common; cells present on one side only; a
    baseline cell whose every common metric is NaN in the baseline (nothing was measured).
    """
    problems = []
    if len(baseline) == 0:
        return ["the baseline holds no cells (a header only?): a check that compares nothing cannot pass; "
                "write the baseline from a study's results.csv"]
    if "filter" not in baseline.columns:
        return [f"the baseline has no 'filter' column (columns: {', '.join(map(str, baseline.columns))}); it is not a results table"]
    keys = _key_cols(baseline)
    lacking = [k for k in keys if k not in results.columns]
    if lacking:
        return [f"the results lack the key column(s) {', '.join(lacking)} that the baseline has; they are not the same study"]
    base_metrics = [m for m in _CHECKED if m in baseline.columns]
    res_metrics = [m for m in _CHECKED if m in results.columns]
    common = [m for m in base_metrics if m in res_metrics]
    for m in base_metrics:
        if m not in res_metrics:
            problems.append(f"metric {m} is in the baseline but not in the results (dropped or renamed?)")
    for m in res_metrics:
        if m not in base_metrics:
            problems.append(f"metric {m} is in the results but not in the baseline (dropped or renamed?)")
    if not common:
        problems.append(f"no metric column in common: the baseline has {', '.join(base_metrics) or 'none'}, the results "
                        f"{', '.join(res_metrics) or 'none'} (of {', '.join(_CHECKED)}); nothing was compared")
        return problems

    def where_of(row):
        return ", ".join(f"{k}={row[k]}" for k in keys)

    for name, df in (("baseline", baseline), ("results", results)):
        dup = df[df.duplicated(keys, keep="first")]
        for _, row in dup.head(20).iterrows():
            problems.append(f"{where_of(row)}: the {name} hold this cell more than once")
        if len(dup) > 20:
            problems.append(f"... and {len(dup) - 20} more duplicated cells in the {name}")
    base = baseline.drop_duplicates(keys)
    res = results[keys + common].drop_duplicates(keys)
    try:
        merged = base.merge(res, on=keys, how="outer", suffixes=("_base", ""), indicator=True)
    except (ValueError, TypeError) as e:
        return problems + [f"the results and the baseline cannot be matched on {', '.join(keys)} ({e})"]
    for _, row in merged.iterrows():
        where = where_of(row)
        if row["_merge"] == "left_only":
            problems.append(f"{where}: cell missing from the results")
            continue
        if row["_merge"] == "right_only":
            problems.append(f"{where}: cell in the results but not in the baseline")
            continue
        measured = 0
        for metric in common:
            a, b = float(row[metric]), float(row[f"{metric}_base"])
            if not np.isnan(b):
                measured += 1
            if np.isnan(a) and np.isnan(b) or a == b:
                continue
            tol = tolerances.get(metric, tolerances.get(_BASE.get(metric, metric), DEFAULT_TOLERANCE))
            if not abs(a - b) <= tol:
                problems.append(f"{where}: {metric} moved from {b:.6g} to {a:.6g} (|change| {abs(a - b):.3g} > tolerance {tol:.3g})")
        if measured == 0:
            problems.append(f"{where}: every metric of this baseline cell ({', '.join(common)}) is NaN: nothing was compared")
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
    """The tolerances of the study that wrote ``results_dir`` (its study.json), {} when there is none."""
    from aliasing.errors import ResultsError

    p = Path(results_dir) / "study.json"
    if not p.is_file():
        return {}
    try:
        tol = json.loads(p.read_text(encoding="utf-8")).get("tolerances", {})
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, AttributeError) as e:
        raise ResultsError(f"{str(p)!r} is corrupt ({e}); re-run the study to rewrite it") from None
    if not isinstance(tol, dict) or any(isinstance(v, bool) or not isinstance(v, (int, float)) or not v >= 0 for v in tol.values()):
        raise ResultsError(f"{str(p)!r}: tolerances must map metric names to numbers >= 0, got {tol!r}; re-run the study")
    return tol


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
