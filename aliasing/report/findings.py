"""The report's findings in words, generated from the results table with their numbers.

`findings(df)` returns a list of `Finding` (a heading word, the sentence, and the numbers it
states, which the tests check against the table): which method wins in each viewing regime and
what it costs against the next cheaper method on the Pareto front, which raw single-metric winners
the aliasing margin excludes, where a texture rotation takes a method's advantage away, the
storage each method pays, and where metrics are undefined. Methods are the table's labels (our
filters, the reference, peers such as ``gl:trilinear``): nothing here names a particular one.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from aliasing.study import analysis as A

__all__ = ["Finding", "findings", "fmt_error", "fmt_ratio", "fmt_ms", "closed_form", "regime_label"]


@dataclass(frozen=True)
class Finding:
    """One sentence of the findings: ``kind`` (a heading word), ``text``, and ``data`` (the numbers
    the sentence states, by name)."""

    kind: str
    text: str
    data: dict = field(default_factory=dict)


def fmt_error(v) -> str:
    return "n/a" if v is None or not np.isfinite(v) else f"{v:.3f}"


def fmt_ratio(r) -> str:
    """A ratio with the digits that matter: two decimals below 2 (1.05x reads apart from 1.12x), one above."""
    return f"{r:.2f}x" if r < 2 else f"{r:.1f}x"


def fmt_ms(t) -> str:
    return f"{t * 1e3:.2f} ms"


def _deg(o) -> str:
    return f"{float(o):g}°"


def _list(items) -> str:
    items = list(items)
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def closed_form(method: str):
    """The storage closed form a registered filter's descriptor declares, or None (peers, the
    reference, frames made elsewhere)."""
    from aliasing.filters import filter_names, get_descriptor

    return get_descriptor(method).storage if method in filter_names() else None


def regime_label(rec) -> str:
    n = rec["n"]
    return f"{rec['regime'].capitalize()} ({', '.join(_deg(o) for o in rec['obliquities'])}; {n} scenario{'s' if n != 1 else ''})"


def _label_method(df) -> dict:
    return dict(zip(df["filter"], df["method"])) if "method" in df.columns else {}


def _winner_findings(df) -> list:
    """Per regime: the least aliasing error, and per obliquity of it what that costs against the
    next cheaper method on the front."""
    out = []
    reg = A._methods_only(df).assign(regime=lambda d: d["obliquity"].map(A.regime_of))
    steps = {r["obliquity"]: r for r in A.cost_steps(reg)}
    for rec in A.regime_fronts(reg, errors=("aliasing_error",)):
        g = reg[reg["regime"] == rec["regime"]]
        w = A.best_of(rec["means"]["aliasing_error"], "lower")
        if w is None:
            out.append(Finding("winner", f"{regime_label(rec)}: the aliasing error is undefined in every scenario (no under-sampled "
                                         f"pixel), so no method wins or loses on it here.", {"regime": rec["regime"]}))
            continue
        head = (f"{regime_label(rec)}: {_list(w.names)} tie for the least aliasing error ({', '.join(fmt_error(v) for v in w.values)})"
                if w.tie else f"{regime_label(rec)}: {w.name} has the least aliasing error (mean {fmt_error(w.values[0])})")
        parts = []
        for o in rec["obliquities"]:
            s = steps.get(o)
            at = f"at {_deg(o)} " if len(rec["obliquities"]) > 1 else ""  # a regime of one obliquity: its label says which
            if s is None:
                parts.append(f"{at}nothing is under-sampled")
                continue
            who = s["winner"] + (f" (tied with {_list(s['tied'])})" if s["tied"] else "")
            if s["next"] is None:
                parts.append(f"{at}{who} is also the cheapest on the front")
            elif s["error"] <= A.TIE_ABS:
                parts.append(f"{at}{who} is exact to within {A.TIE_ABS:g} ({fmt_error(s['error'])}) where {s['next']}, the next "
                             f"cheaper on the front, leaves {fmt_error(s['next_error'])}, for {fmt_ratio(s['time_ratio'])} the shading time")
            else:
                parts.append(f"{at}{who} has {fmt_ratio(s['error_ratio'])} less aliasing error than {s['next']} for "
                             f"{fmt_ratio(s['time_ratio'])} the shading time")
        n_def = A.method_means(g, "aliasing_error")[1]
        text = head + "; " + "; ".join(parts) + "."
        if n_def < rec["n"]:
            text += f" (Aliasing error is defined in {n_def} of the {rec['n']} scenarios; the others have no under-sampled pixel.)"
        out.append(Finding("winner", text, {"regime": rec["regime"], "winner": w.names, "steps": [steps[o] for o in rec["obliquities"]
                                                                                                  if o in steps]}))
    if out:
        out.append(Finding("cost", "\"Next cheaper\" is the method just below in shading time on the Pareto front of mean aliasing error "
                                   "against mean shading time (every method off the front is beaten on both by one on it); ratios are of "
                                   "means over the obliquity's scenarios, times at the study's resolution.", {}))
    return out


def _margin_findings(df, summary=None) -> list:
    """Single-metric winners the aliasing margin excludes (a method that aliases can look sharp)."""
    out = []
    for row in A.group_summary(df) if summary is None else summary:
        o = row["obliquity"]
        if not row["defined"]:
            continue
        g = A._methods_only(df)
        g = g[g["obliquity"] == o]
        alias = A.method_means(g, "aliasing_error")[0]
        best_alias = row["aliasing"]
        for metric, word in (("blur", "least blur"), ("rmse", "least RMS error")):
            if metric not in g.columns or row.get(metric) is None:
                continue
            raw = A.best_of(A.method_means(g, metric)[0], A._direction(metric))
            if raw is None or raw.name in row["eligible"]:
                continue
            best = float(best_alias.values[0])
            # a ratio to an (almost) exact best says nothing: name the best's value instead
            against = (f"{fmt_ratio(alias[raw.name] / best)} that of {best_alias.name}" if best >= A.SHOWCASE_FLOOR
                       else f"where {best_alias.name} is exact to {fmt_error(best)}")
            out.append(Finding("margin", f"At {_deg(o)} {raw.name} would have the {word} ({raw.values[0]:.3f}), but its aliasing error "
                                         f"is {fmt_error(alias[raw.name])}, {against}: outside the "
                                         f"margin, so {row[metric].name} wins ({row[metric].values[0]:.3f}).",
                               {"obliquity": o, "metric": metric, "excluded": raw.name, "winner": row[metric].name}))
    return out


def _rotation_findings(df) -> list:
    out = []
    for r in A.rotation_reversals(df):
        beats = ", ".join(f"{_deg(o)} ({fmt_ratio(x)} less)" if np.isfinite(x) and x < 1e3 else f"{_deg(o)} (exact where {r['b']} is not)"
                          for o, x in r["beats"])
        lost = ", ".join(f"{_deg(o)} ({fmt_ratio(x)})" for o, x in r["lost"])
        text = (f"At rotation {_deg(r['rotation0'])} {r['a']} has less aliasing error than {r['b']} (cheaper in shading time) at {beats}; "
                f"rotating the texture by {_deg(r['rotation'])} takes that away at {lost}, within {A.WIN_REL:.0%}")
        if r["kept"]:
            text += f", and leaves it at {', '.join(f'{_deg(o)} ({fmt_ratio(x)})' for o, x in r['kept'])}"
        out.append(Finding("rotation", text + ".", r))
    return out


def _storage_findings(df) -> list:
    d = A._methods_only(df)
    if "storage_ratio" not in d.columns:
        return []
    methods = _label_method(d)
    ratio = d.groupby("filter")["storage_ratio"].mean()
    groups = {}
    for label in dict.fromkeys(d["filter"]):
        v = ratio.get(label, np.nan)
        if not np.isfinite(v):
            continue
        cf = closed_form(methods.get(label, label))
        groups.setdefault((round(float(v), 3), cf), []).append(label)
    if not groups:
        return []
    parts = [f"{v:.3f}x" + (f" (closed form {cf})" if cf else "") + f": {_list(names)}" for (v, cf), names in sorted(groups.items(), key=lambda kv: (kv[0][0], kv[0][1] or ""))]
    return [Finding("storage", "Storage paid, measured from the arrays against the base texture: " + "; ".join(parts) + ".",
                    {"groups": {names[0] if len(names) == 1 else tuple(names): v for (v, _), names in groups.items()}})]


def _axis_value(axis, x) -> str:
    if isinstance(x, (float, np.floating)):
        return _deg(x) if axis in ("obliquity", "rotation") else f"{x:g}"
    return str(x)


def _independent(cols, rows) -> list:
    """``cols`` less those whose value follows from one kept before them over ``rows`` (a fixed
    texture's texture_size and checks follow from its name): named axes (strings) are kept first."""
    cols = sorted(cols, key=lambda c: not any(isinstance(r[c], str) for r in rows))
    kept = []
    for c in cols:
        if not any(len({(r[k], r[c]) for r in rows}) == len({r[k] for r in rows}) for k in kept):
            kept.append(c)
    return kept


def _scenario_words(rows, axes, rows_all) -> str:
    """'at 0°: distances 2, 4, 8' style description of a set of scenarios (obliquity, distance, and
    the other axes that vary where they matter; ``rows_all``: every scenario of the study)."""
    by_o = {}
    for r in rows:
        by_o.setdefault(r["obliquity"], []).append(r)
    parts = []
    others = _independent([c for c in axes if c not in ("obliquity", "distance") and axes[c] > 1], rows_all)
    for o in sorted(by_o):
        ds = {}
        for r in by_o[o]:
            ds.setdefault(r["distance"], []).append(r)
        words = []
        for dist in sorted(ds):
            qual = [f"{c.replace('_', ' ')} {', '.join(_axis_value(c, x) for x in sorted({r[c] for r in ds[dist]}))}"
                    for c in others if len({r[c] for r in ds[dist]}) < axes[c]]
            words.append(f"{dist:g}" + (f" ({'; '.join(qual)} only)" if qual else ""))
        parts.append(f"at {_deg(o)} distance{'s' if len(words) > 1 else ''} {', '.join(words)}")
    return "; ".join(parts)


def _blank_findings(df) -> list:
    d = A._methods_only(df)
    if "notes" not in d.columns:
        return []
    scen = A._scen_cols(d)
    per = d.drop_duplicates(scen)
    axes = {c: d[c].nunique() for c in scen}
    out = []
    for metric in ("aliasing_error", "blur", "blur_magnified"):
        if metric not in d.columns:
            continue
        why = per["notes"].map(lambda n, metric=metric: A.undefined_why(n, metric))
        empty = per[why.notna()]
        if not len(empty):
            continue
        reasons = _list(sorted(set(why.dropna())))
        out.append(Finding("blank", f"{metric.replace('_', ' ').capitalize()} is undefined in {len(empty)} of {len(per)} scenarios, "
                                    f"{_scenario_words(empty.to_dict('records'), axes, per.to_dict('records'))}: {reasons}. The tables and heatmaps leave those "
                                    f"cells blank (hatched, n/a), never 0.", {"metric": metric, "n": len(empty)}))
    return out


def findings(df, summary=None) -> list:
    """Every `Finding` of a results table, in the order the report shows them (``summary``: the
    table's `aliasing.study.analysis.group_summary`, where the caller has it)."""
    df = A.with_scenario_ids(df)
    return _winner_findings(df) + _margin_findings(df, summary) + _rotation_findings(df) + _storage_findings(df) + _blank_findings(df)
