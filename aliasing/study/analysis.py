"""Reading a results table: the Pareto front of error against time, cost growth, and what the
report says: viewing regimes, per-method means over comparable scenarios, winners
among methods that do not alias, the per-regime Pareto fronts, the reversals a texture rotation
causes, and the showcase scenario. Its check against a baseline is `aliasing.study.check`.

Everything here sees methods only (the table's ``filter`` label and ``method`` column): our filters,
peers such as ``gl:trilinear`` and frames made elsewhere are rows like any other.
"""

from __future__ import annotations

import numpy as np

from aliasing.study.spec import AXES

__all__ = ["pareto_front", "pareto_table", "fit_exponent", "cost_growth", "REGIMES",
           "regime_of", "regime_rule", "method_means", "Winner", "best_of", "eligible", "ALIAS_MARGIN", "TIE_REL", "TIE_ABS",
           "TIME_TIE_REL", "group_summary", "cost_steps", "regime_fronts", "rotation_reversals", "WIN_REL", "undefined_why",
           "showcase_scenario", "SHOWCASE_FLOOR", "with_scenario_ids", "SCENARIO_ID"]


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


# -- what the report reads off the table -----------------------------------------------------------
#: Viewing regimes by obliquity t (degrees between the plane's normal and the direction to the
#: eye): a plane is foreshortened by cos t, so a pixel's footprint at the plane's centre is about
#: 1 / cos t times longer than wide: below 1.15 when facing (t < 30), up to 3.9 oblique (t < 75),
#: and from 3.9 to unbounded at grazing angles (t >= 75), where only footprint-shaped filters keep detail.
REGIMES = (("facing", 0.0, 30.0), ("oblique", 30.0, 75.0), ("grazing", 75.0, float("inf")))

#: A single-metric winner ("least blur", "fastest") is chosen only among the methods whose mean
#: aliasing error is at most ALIAS_MARGIN[0] x the best + ALIAS_MARGIN[1]: a method that aliases
#: can look sharp (it keeps all the energy the blur measure counts) or fast, but is no answer.
#: 0.02 absolute (2% of the checker's contrast, RMS) keeps a near-zero best (an exact filter in one
#: scenario) from excluding every other method.
ALIAS_MARGIN = (1.5, 0.02)
#: Two scores tie when they differ by at most TIE_REL of the better one's magnitude or TIE_ABS
#: (metrics on the checker's [0, 1] scale); times tie within TIME_TIE_REL (best-of-repeats shading
#: times moved by up to 10% between runs on the 2-core machine).
TIE_REL, TIE_ABS, TIME_TIE_REL = 0.05, 0.002, 0.10
#: One method beats another when its error is at least WIN_REL smaller (1 + WIN_REL times less).
WIN_REL = 0.10
#: The best error of the showcase rule's worst/best ratio is floored here (no division by ~0).
SHOWCASE_FLOOR = 1e-3


def regime_of(obliquity) -> str:
    """The `REGIMES` name of an obliquity in degrees."""
    o = float(obliquity)
    for name, lo, hi in REGIMES:
        if lo <= o < hi:
            return name
    return REGIMES[0][0] if o < REGIMES[0][1] else REGIMES[-1][0]


def regime_rule() -> str:
    """The regimes' definition in words, for the report."""
    parts = []
    for name, lo, hi in REGIMES:
        aniso_lo, aniso_hi = 1 / np.cos(np.radians(lo)), (1 / np.cos(np.radians(hi)) if np.isfinite(hi) and hi < 90 else np.inf)
        if np.isfinite(hi):
            parts.append(f"{name}: obliquity {lo:g}° to below {hi:g}° (footprint {aniso_lo:.2g} to {aniso_hi:.2g} times longer than wide)")
        else:
            parts.append(f"{name}: obliquity {lo:g}° and more (footprint {aniso_lo:.2g} times longer than wide and beyond)")
    return "; ".join(parts)


def _scen_cols(df) -> list:
    return [c for c in AXES if c in df.columns]


#: A column `with_scenario_ids` adds: one integer per scenario (the axes' values), so that the many
#: means of a report group by one key instead of eight.
SCENARIO_ID = "_scenario_id"


def with_scenario_ids(df):
    """``df`` with the `SCENARIO_ID` column (unchanged where it has one)."""
    if SCENARIO_ID in df.columns:
        return df
    scen = _scen_cols(df)
    ids = df.groupby(scen, dropna=False, sort=False).ngroup() if scen else 0
    return df.assign(**{SCENARIO_ID: ids})


def _methods_only(df):
    return df[df["method"] != "reference"] if "method" in df.columns else df


def method_means(df, metric: str):
    """(means, n): the mean of ``metric`` per method (the table's ``filter`` label; the reference
    left out) over the scenarios of ``df`` where every method that has a value anywhere has one,
    so that every mean is over the same scenarios; n counts them. Where no scenario has every
    method's value, each method's mean is over its own defined cells (n = 0). A method with no
    value at all is NaN: nothing was measured, never a perfect score."""
    import pandas as pd

    d = _methods_only(df)
    labels = list(dict.fromkeys(d["filter"]))
    if metric not in d.columns or not len(d):
        return pd.Series(np.nan, index=labels, dtype=float), 0
    d = with_scenario_ids(d)
    vals = pd.to_numeric(d[metric], errors="coerce").replace([np.inf, -np.inf], np.nan)
    wide = vals.groupby([d[SCENARIO_ID], d["filter"]]).mean().unstack("filter")
    wide = wide.reindex(columns=labels)
    some = wide.columns[wide.notna().any()]
    full = wide[some].dropna()
    if len(full):
        return full.mean().reindex(labels), len(full)
    return wide.mean().reindex(labels), 0


class Winner:
    """The best method of one score (and every method tied with it), among ``pool``."""

    def __init__(self, names, values, pool, direction):
        self.names, self.values, self.pool, self.direction = tuple(names), tuple(values), tuple(pool), direction

    @property
    def name(self) -> str:
        return self.names[0]

    @property
    def tie(self) -> bool:
        return len(self.names) > 1

    def __repr__(self):
        return f"Winner({self.names}, {self.values})"


def best_of(scores, direction: str = "lower", *, rel: float = TIE_REL, abs_tol: float = TIE_ABS, pool=None):
    """The `Winner` of a Series of scores (index: method labels) or None when no score is finite.
    ``direction`` as the metric registry's: "lower", "higher" or "zero" (|score| lower). Every
    method whose score is within max(rel x |best|, abs_tol) of the best ties with it; the names are
    ordered best first."""
    import pandas as pd

    s = pd.Series(scores, dtype=float)
    if pool is not None:
        s = s.reindex([p for p in pool if p in s.index])
    s = s[np.isfinite(s.to_numpy())]
    if not len(s):
        return None
    key = {"lower": s, "higher": -s, "zero": s.abs()}[direction]
    key = key.sort_values(kind="stable")
    best = float(key.iloc[0])
    tol = max(rel * abs(float(s[key.index[0]])), abs_tol)
    tied = [n for n in key.index if float(key[n]) - best <= tol]
    return Winner(tied, [float(s[n]) for n in tied], list(s.index), direction)


def eligible(aliasing_means, margin=ALIAS_MARGIN) -> tuple:
    """(methods, defined): the methods whose mean aliasing error is within ``margin`` of the best
    (``error <= margin[0] * best + margin[1]``), in the order given; where no aliasing error is
    defined (no under-sampled pixel anywhere) every method is eligible and ``defined`` is False."""
    import pandas as pd

    s = pd.Series(aliasing_means, dtype=float)
    fin = s[np.isfinite(s.to_numpy())]
    if not len(fin):
        return tuple(s.index), False
    limit = margin[0] * float(fin.min()) + margin[1]
    return tuple(n for n in s.index if np.isfinite(s[n]) and s[n] <= limit), True


def _direction(metric: str) -> str:
    from aliasing.metrics import METRICS

    return METRICS[metric].direction if metric in METRICS else "lower"


def group_summary(df, by: str = "obliquity", metrics=("blur", "rmse"), time: str = "time_shade_s", margin=ALIAS_MARGIN) -> list:
    """Per value of ``by`` (sorted): the least aliasing error among all methods, then each of
    ``metrics`` and the fastest ``time`` among the `eligible` methods only. Each row: {by: value,
    "n": scenarios, "aliasing": Winner, "eligible": methods, "defined": bool, metric: Winner, ...,
    "fastest": Winner} (a Winner is None where nothing was measured)."""
    d = with_scenario_ids(_methods_only(df))
    rows = []
    for value, g in sorted(d.groupby(by), key=lambda kv: kv[0]):
        alias, n = method_means(g, "aliasing_error")
        pool, defined = eligible(alias, margin)
        row = {by: value, "n": n, "aliasing": best_of(alias, "lower"), "eligible": pool, "defined": defined}
        for m in metrics:
            if m in g.columns:
                row[m] = best_of(method_means(g, m)[0], _direction(m), pool=pool)
        row["fastest"] = best_of(method_means(g, time)[0], "lower", rel=TIME_TIE_REL, abs_tol=0.0, pool=pool)
        rows.append(row)
    return rows


def _front(err, tim) -> list:
    """Method labels on the Pareto front of (err, tim) means, cheapest first."""
    ok = [n for n in err.index if np.isfinite(err[n]) and n in tim.index and np.isfinite(tim[n])]
    if not ok:
        return []
    idx = pareto_front(err[ok].to_numpy(), tim[ok].to_numpy())
    return [ok[i] for i in idx]


def cost_steps(df, by: str = "obliquity", error: str = "aliasing_error", time: str = "time_shade_s") -> list:
    """Per value of ``by``: the method with the least ``error`` (the cheapest of a tie) against
    the next cheaper method on the Pareto front of (error, time): {by, "winner", "tied", "next",
    "error", "next_error", "error_ratio" (next's error / the winner's), "time_ratio" (the winner's
    time / next's), "front"}; "next" is None where the winner is the cheapest on the front."""
    d = with_scenario_ids(_methods_only(df))
    out = []
    for value, g in sorted(d.groupby(by), key=lambda kv: kv[0]):
        err, _ = method_means(g, error)
        tim, _ = method_means(g, time)
        w = best_of(err, "lower")
        if w is None:
            continue
        front = _front(err, tim)
        # the cheapest of the tied methods is the one worth naming (all tied are equally accurate)
        timed = [n for n in w.names if np.isfinite(tim.get(n, np.nan))]
        win = min(timed, key=lambda n: tim[n]) if timed else w.name
        cheaper = [n for n in front if tim[n] < tim.get(win, np.inf) and n not in w.names]
        nxt = cheaper[-1] if cheaper else None
        rec = {by: value, "winner": win, "tied": tuple(n for n in w.names if n != win), "next": nxt, "error": float(err[win]),
               "time": float(tim.get(win, np.nan)), "front": front}
        if nxt is not None:
            rec.update(next_error=float(err[nxt]), next_time=float(tim[nxt]), error_ratio=float(err[nxt] / err[win]) if err[win] > 0
                       else float("inf"), time_ratio=float(tim[win] / tim[nxt]))
        out.append(rec)
    return out


def regime_fronts(df, errors=("aliasing_error", "rmse"), time: str = "time_shade_s", *, include_all: bool = False) -> list:
    """Per regime present (in `REGIMES` order), and with ``include_all`` one more for every
    scenario ("all scenarios"): {"regime", "obliquities", "n" (scenarios), "means": {error:
    Series}, "time": Series, "fronts": {error: [labels, cheapest first]}}."""
    d = with_scenario_ids(_methods_only(df))
    reg = d["obliquity"].map(regime_of)
    groups = [(name, d[reg == name]) for name, _, _ in REGIMES] + ([("all scenarios", d)] if include_all else [])
    out = []
    for name, g in groups:
        if not len(g):
            continue
        tim, _ = method_means(g, time)
        means, fronts = {}, {}
        for e in errors:
            if e in g.columns:
                means[e], _ = method_means(g, e)
                fronts[e] = _front(means[e], tim)
        out.append({"regime": name, "obliquities": sorted(g["obliquity"].unique().tolist()),
                    "n": int(g.groupby(_scen_cols(g), dropna=False).ngroups), "means": means, "time": tim, "fronts": fronts})
    return out


def rotation_reversals(df, error: str = "aliasing_error", time: str = "time_shade_s", win: float = WIN_REL) -> list:
    """Where a texture rotation takes a method's advantage away: pairs (a, b), b cheaper than a
    (mean shading time over the study), where a has at least (1 + win) times less ``error`` than b
    at the study's first rotation at some obliquities (means over the other axes) and, at another
    rotation, no longer at some of those. One pair per method a (the b nearest it in time), as
    {"a", "b", "rotation0", "rotation", "beats": [(obliquity, b/a ratio)], "lost": [(obliquity,
    ratio at that rotation)], "kept": [...]}; [] where the study has a single rotation."""
    d = with_scenario_ids(_methods_only(df))
    if "rotation" not in d.columns or d["rotation"].nunique() < 2:
        return []
    rots = sorted(d["rotation"].unique())
    tim, _ = method_means(d, time)
    means = {}
    for (r, o), g in d.groupby(["rotation", "obliquity"]):
        means[(r, o)] = method_means(g, error)[0]
    obls = sorted(d["obliquity"].unique())
    out = []
    labels = [n for n in tim.index if np.isfinite(tim[n])]
    for a in labels:
        best = None
        for b in sorted((b for b in labels if b != a and tim[b] < tim[a]), key=lambda b: -tim[b]):
            def ratio(r, o):
                m = means.get((r, o))
                if m is None or not (np.isfinite(m.get(a, np.nan)) and np.isfinite(m.get(b, np.nan))) or m[a] <= 0:
                    return np.nan
                return float(m[b] / m[a])
            beats = [(o, ratio(rots[0], o)) for o in obls if ratio(rots[0], o) >= 1 + win]
            if not beats:
                continue
            for r in rots[1:]:
                lost = [(o, ratio(r, o)) for o, _ in beats if ratio(r, o) < 1 + win]
                if lost:
                    kept = [(o, ratio(r, o)) for o, _ in beats if ratio(r, o) >= 1 + win]
                    best = {"a": a, "b": b, "rotation0": rots[0], "rotation": r, "beats": beats, "lost": lost, "kept": kept}
                    break
            if best:
                break
        if best:
            out.append(best)
    return out


def undefined_why(notes, metric: str) -> str | None:
    """Why ``metric`` is NaN in a row, read from its ``notes`` ("metric: NaN, why; ..."), or None."""
    if not isinstance(notes, str):
        return None
    for part in notes.split("; "):
        head, _, why = part.partition(": NaN, ")
        if head.strip() == metric and why:
            return why.strip()
    return None


def showcase_scenario(df, error: str = "aliasing_error") -> tuple:
    """(scenario, rule, spread): the scenario the report renders large. The rule: the study's
    most oblique plane (the one nearest the horizon, where the methods differ most visibly), and,
    among its scenarios (perspective interpolation and the fewest subdivisions where those vary),
    the one where the methods' ``error`` spreads most, as the ratio of the worst to the best (the
    best floored at `SHOWCASE_FLOOR`); the RMS error where ``error`` is nowhere defined. ``spread``:
    {"metric", "worst", "best", "ratio"}."""
    d = _methods_only(df)
    for col, pick in (("interpolation", "perspective"), ("subdivisions", None)):
        if col in d.columns and d[col].nunique() > 1:
            keep = (d[col] == pick) if pick is not None and (d[col] == pick).any() else (d[col] == d[col].min())
            d = d[keep]
    top = d[d["obliquity"] == d["obliquity"].max()]
    scen = _scen_cols(top)
    metric = error if error in top.columns and np.isfinite(pd_num(top[error])).any() else "rmse"
    best_key, best = None, None
    for key, g in top.groupby(scen, dropna=False, sort=True):
        v = g.groupby("filter")[metric].mean()
        v = v[np.isfinite(v.to_numpy(float))]
        if not len(v):
            continue
        ratio = float(v.max() / max(float(v.min()), SHOWCASE_FLOOR))
        if best is None or ratio > best["ratio"] * (1 + 1e-9):
            best_key, best = key, {"metric": metric, "worst": str(v.idxmax()), "best": str(v.idxmin()), "ratio": ratio}
    if best_key is None:  # nothing measured at the top obliquity: its first scenario
        best_key = tuple(top.iloc[0][scen])
        best = {"metric": metric, "worst": None, "best": None, "ratio": float("nan")}
    key = best_key if isinstance(best_key, tuple) else (best_key,)
    scenario = {c: _plain(v) for c, v in zip(scen, key)}
    rule = (f"the study's most oblique plane (obliquity {scenario['obliquity']:g}°, the one nearest the horizon) and, among its "
            f"scenarios, the one where the methods' {metric.replace('_', ' ')} spreads most (worst / best, the best floored at "
            f"{SHOWCASE_FLOOR:g})")
    return scenario, rule, best


def pd_num(series) -> np.ndarray:
    import pandas as pd

    return pd.to_numeric(series, errors="coerce").to_numpy(float)


def _plain(v):
    """A table value as a plain Python number or string (JSON and the scene builder take it)."""
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.floating, float)):
        return float(v)
    return v.item() if hasattr(v, "item") else v
