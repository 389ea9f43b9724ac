"""Comparing a study's results against a baseline (`aliasing check`).

A *baseline* is a results table (a study's ``results.csv``, e.g. ``studies/baselines/ci_small.csv``)
that pins the numbers of its cells. `compare` matches the cells of both tables on the study's axes
and the filter label, and compares every checked column (each registered metric, its suffixed
pixel-set columns such as ``rmse_edges``, and the diagnostics ``mean_lod`` and ``texels_per_pixel``)
within an absolute tolerance. It returns a `Comparison`: per (method, metric) a `MetricSummary`,
every value that moved beyond its tolerance (`CellChange`), the cells on one side only, and what
made the comparison incomplete (`Problem`).

Which way is better comes from the metric registry (`aliasing.metrics.Metric.direction`): lower,
higher, or closer to 0 (``zero``); a diagnostic has no better direction and is reported as changed.
A tolerance comes from the study's ``[tolerances]`` (the results' ``study.json``): the column's
own, else its metric's (``rmse`` for ``rmse_edges``); else the registry's `Metric.tolerance`; else
`DIAGNOSTIC_TOLERANCE`. Every tolerance used is reported with where it came from.

Exit codes of `aliasing check` (`Comparison.exit_code`):

- 0: every cell of the baseline was compared and every value held within its tolerance. Cells in
  the results only (the study grew) are listed and do not fail, unless ``--strict``.
- 1: a value moved beyond its tolerance in either direction, a baseline cell is missing from the
  results, or the comparison is incomplete (duplicated cells, missing key columns, a metric column
  on one side only, no metric in common, an empty baseline, a baseline cell whose metrics are all
  NaN). An improvement fails too: a baseline pins numbers, so new ones are accepted deliberately
  (``--update-baseline``), never drift in unseen.
- 2: a usage or input error (an unreadable table or study.json, a bad path).

A row's ``fingerprint`` (a digest of the code that computed it), where both sides have one, says per
method whether its code changed; it never fails a check by itself.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from aliasing.metrics import METRICS, metric_column, metric_names
from aliasing.pixel_sets import DEFAULT_PIXEL_SET, PIXEL_SETS
from aliasing.study.spec import AXES

__all__ = ["compare", "Comparison", "MetricSummary", "CellChange", "Cell", "Problem", "Tolerance", "CHECKED", "DIAGNOSTICS",
           "DIAGNOSTIC_TOLERANCE", "DETAIL_LIMIT", "tolerance_for", "direction_of", "load_tolerances", "format_text", "junit_xml",
           "results_csv", "check_baseline_target", "write_baseline"]

#: The per-cell diagnostics `compare` checks besides the registered metrics; they have no better direction.
DIAGNOSTICS = ("mean_lod", "texels_per_pixel")
#: Tolerance of a diagnostic the study names none for: mip levels and texel counts from the same
#: deterministic kernels, order 1-100, as ``studies/ci_small.toml`` pins them.
DIAGNOSTIC_TOLERANCE = 1e-9
#: What `compare` checks: every registered metric, the diagnostics, the suffixed pixel-set columns.
CHECKED = (tuple(metric_names()) + DIAGNOSTICS
           + tuple(metric_column(m, p) for p in PIXEL_SETS if p != DEFAULT_PIXEL_SET for m in METRICS if METRICS[m].per_pixel_set))
#: A suffixed column (rmse_edges) takes its own tolerance, else its metric's.
_BASE = {metric_column(m, p): m for p in PIXEL_SETS for m in METRICS}
#: Changed cells shown per (method, metric) in the text; the JSON and JUnit outputs hold them all.
DETAIL_LIMIT = 50
#: Problems of one kind (duplicated cells, unmeasured cells) listed before "... and N more".
_PROBLEM_LIMIT = 20
_ONE_SCENARIO = "(the only scenario)"


@dataclass(frozen=True)
class Tolerance:
    """The absolute tolerance of one checked column: ``source`` is ``study`` (its ``[tolerances]``,
    under the name ``key``: the column or its metric), ``registry`` (`Metric.tolerance`) or
    ``diagnostic`` (`DIAGNOSTIC_TOLERANCE`)."""

    column: str
    value: float
    source: str
    key: str


@dataclass(frozen=True)
class Cell:
    """One cell: its method (the table's ``filter`` label), its scenario (``distance=4
    obliquity=75``: the axes that vary across both tables) and every key value."""

    method: str
    scenario: str
    key: dict


@dataclass(frozen=True)
class CellChange:
    """A value that moved beyond its tolerance: ``change`` = result - baseline; ``verdict`` is
    ``worse``, ``better`` or ``changed`` (no better direction, a sign flip around 0 for a ``zero``
    metric, or a NaN on one side)."""

    method: str
    metric: str
    scenario: str
    key: dict
    baseline: float
    result: float
    change: float
    tolerance: float
    verdict: str


@dataclass(frozen=True)
class MetricSummary:
    """One (method, metric): cells compared, how many moved beyond tolerance and which way, the
    largest change among all compared cells (within tolerance too; NaN when none is finite) and
    its scenario, and whether the method's code changed (``changed``, ``same`` or ``unknown``)."""

    method: str
    metric: str
    direction: str
    tolerance: float
    compared: int
    worse: int
    better: int
    changed: int
    largest_change: float
    largest_at: str
    code: str

    @property
    def failed(self) -> bool:
        return bool(self.worse or self.better or self.changed)


@dataclass(frozen=True)
class Problem:
    """Something that makes the comparison incomplete; it always fails the check."""

    kind: str
    message: str


@dataclass(frozen=True)
class Comparison:
    """The whole comparison of a results table against a baseline (`compare`)."""

    baseline_cells: int = 0
    result_cells: int = 0
    keys: tuple = ()
    varying: tuple = ()
    metrics: tuple = ()
    tolerances: tuple = ()
    summary: tuple = ()
    changes: tuple = ()
    missing: tuple = ()
    extra: tuple = ()
    problems: tuple = ()
    code: dict = field(default_factory=dict)

    def failed(self, strict: bool = False) -> bool:
        """Whether the check fails: a change beyond tolerance, a missing cell, a problem; extra cells with ``strict``."""
        return bool(self.changes or self.missing or self.problems or (strict and self.extra))

    def exit_code(self, strict: bool = False) -> int:
        return 1 if self.failed(strict) else 0

    def to_dict(self, strict: bool = False) -> dict:
        """Everything, as plain JSON values (NaN and infinities as None)."""
        d = {"failed": self.failed(strict), "exit_code": self.exit_code(strict), "strict": strict, **asdict(self)}
        return _plain(d)

    def to_json(self, strict: bool = False) -> str:
        return json.dumps(self.to_dict(strict), indent=1, allow_nan=False)


def _plain(v):
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def direction_of(column: str) -> str:
    """``lower``, ``higher`` or ``zero`` (the registry's direction of the column's metric), ``none`` for a diagnostic."""
    m = METRICS.get(_BASE.get(column, column))
    return m.direction if m is not None else "none"


def tolerance_for(column: str, tolerances: dict) -> Tolerance:
    """The tolerance of ``column``: the study's for the column, else for its metric, else the
    registry's default, else `DIAGNOSTIC_TOLERANCE`."""
    base = _BASE.get(column, column)
    for key in (column, base):
        if key in tolerances:
            return Tolerance(column, float(tolerances[key]), "study", key)
    if base in METRICS:
        return Tolerance(column, float(METRICS[base].tolerance), "registry", base)
    return Tolerance(column, DIAGNOSTIC_TOLERANCE, "diagnostic", column)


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
    if not isinstance(tol, dict) or any(isinstance(v, bool) or not isinstance(v, (int, float)) or not v >= 0 or not math.isfinite(v)
                                        for v in tol.values()):
        raise ResultsError(f"{str(p)!r}: tolerances must map metric names to finite numbers >= 0, got {tol!r}; re-run the study")
    return tol


def pinned_path(baseline) -> Path:
    """Where a baseline's tolerances are pinned: ``NAME.tolerances.json`` beside ``NAME.csv``."""
    b = Path(baseline)
    return b.with_name(b.stem + ".tolerances.json")


def pinned_tolerances(baseline):
    """The tolerances written with ``baseline`` by ``--update-baseline`` ({column: tolerance}), or
    None for a baseline that has none pinned."""
    from aliasing.errors import ResultsError

    p = pinned_path(baseline)
    if not p.is_file():
        return None
    try:
        tol = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ResultsError(f"{str(p)!r} (the baseline's pinned tolerances) is corrupt ({e}); re-take the baseline with "
                           f"--update-baseline") from None
    if not isinstance(tol, dict) or any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0
                                        for v in tol.values()):
        raise ResultsError(f"{str(p)!r}: must map columns to finite tolerances >= 0; re-take the baseline with --update-baseline")
    return tol


def effective_tolerances(results_tolerances: dict, pinned) -> tuple[dict, list]:
    """(the tolerances to check with, problems): a baseline's pinned tolerances win over the
    results' study file, and a results' tolerance looser than the pinned one (the side being
    checked loosening its own check) is a problem, named, that fails the check."""
    if pinned is None:
        return dict(results_tolerances), []
    problems = []
    for col in CHECKED:
        want, got = tolerance_for(col, pinned).value, tolerance_for(col, results_tolerances).value
        if got > want:
            problems.append(Problem("tolerance", f"the results' study loosens the tolerance of {col} from {want:g} (pinned with "
                                                 f"the baseline) to {got:g}; tolerances change with the baseline, deliberately: "
                                                 f"re-take it with --update-baseline"))
    return dict(pinned), problems


def _key_cols(df):
    return [c for c in list(AXES) + ["filter"] if c in df.columns]


def _value_text(v) -> str:
    if isinstance(v, (float, np.floating)):
        return str(int(v)) if math.isfinite(v) and float(v).is_integer() else f"{v:g}"
    return str(v)


def _numbers(series, column, side, problems):
    """``series`` as float64; a value that is no number becomes NaN and a problem."""
    import pandas as pd

    num = pd.to_numeric(series, errors="coerce")
    bad = series[num.isna() & series.notna() & ~series.astype(str).str.strip().str.lower().isin(["nan", "inf", "-inf"])]
    if len(bad):
        problems.append(Problem("not-a-number", f"column {column} of the {side} holds {bad.iloc[0]!r}, not a number; "
                                                f"fix the file or re-run the study"))
    return num.to_numpy(dtype=float)


def _verdict(direction: str, base: float, res: float) -> str:
    if math.isnan(base) or math.isnan(res) or direction == "none":
        return "changed"
    if direction == "zero":
        a, b = abs(res), abs(base)
        return "better" if a < b else "worse" if a > b else "changed"
    up = res > base
    return ("better" if up else "worse") if direction == "higher" else ("worse" if up else "better")


def compare(results, baseline, tolerances: dict | None = None) -> Comparison:
    """Compare ``results`` against ``baseline`` (DataFrames of results tables) within
    ``tolerances`` (a study's ``[tolerances]``: column or metric -> absolute tolerance; missing
    ones from `tolerance_for`). The check passes (`Comparison.failed` is False) only when at least
    one metric of every baseline cell was compared and held.

    Problems (incomplete): a baseline with no rows, no filter column or duplicated cells; results
    with duplicated cells; a key column of the baseline the results lack; a metric column on one
    side only (renamed or dropped); no metric column in common; keys that cannot be matched; a
    baseline cell whose every common metric is NaN in the baseline (nothing was measured). Cells
    in the baseline only are `Comparison.missing` (they fail), in the results only
    `Comparison.extra` (they fail with ``strict``).
    """
    tolerances = dict(tolerances or {})
    n_base, n_res = len(baseline), len(results)
    if n_base == 0:
        return Comparison(0, n_res, problems=(Problem("empty-baseline", "the baseline holds no cells (a header only?): a check "
                                                      "that compares nothing cannot pass; write the baseline from a study's "
                                                      "results.csv"),))
    if "filter" not in baseline.columns:
        return Comparison(n_base, n_res, problems=(Problem("not-results", f"the baseline has no 'filter' column (columns: "
                                                           f"{', '.join(map(str, baseline.columns))}); it is not a results table"),))
    keys = _key_cols(baseline)
    lacking = [k for k in keys if k not in results.columns]
    if lacking:
        return Comparison(n_base, n_res, tuple(keys), problems=(Problem("key-columns", f"the results lack the key column(s) "
                          f"{', '.join(lacking)} that the baseline has; they are not the same study"),))
    problems = []
    base_metrics = [m for m in CHECKED if m in baseline.columns]
    res_metrics = [m for m in CHECKED if m in results.columns]
    common = [m for m in base_metrics if m in res_metrics]
    for m in base_metrics:
        if m not in res_metrics:
            problems.append(Problem("metric-columns", f"metric {m} is in the baseline but not in the results (dropped or renamed?)"))
    for m in res_metrics:
        if m not in base_metrics:
            problems.append(Problem("metric-columns", f"metric {m} is in the results but not in the baseline (dropped or renamed?)"))
    if not common:
        problems.append(Problem("no-common-metric", f"no metric column in common: the baseline has {', '.join(base_metrics) or 'none'}, "
                                f"the results {', '.join(res_metrics) or 'none'} (of {', '.join(CHECKED)}); nothing was compared"))
        return Comparison(n_base, n_res, tuple(keys), problems=tuple(problems))

    import pandas as pd

    both_keys = pd.concat([baseline[keys].astype(object), results[keys].astype(object)], ignore_index=True)
    varying = tuple(k for k in keys if k != "filter" and both_keys[k].nunique(dropna=False) > 1)

    def cell_of(row) -> Cell:
        scen = " ".join(f"{k}={_value_text(row[k])}" for k in varying) or _ONE_SCENARIO
        return Cell(str(row["filter"]), scen, {k: row[k] for k in keys})

    for name, df in (("baseline", baseline), ("results", results)):
        dup = df[df.duplicated(keys, keep="first")]
        for _, row in dup.head(_PROBLEM_LIMIT).iterrows():
            c = cell_of(row)
            problems.append(Problem("duplicate", f"{c.method} {c.scenario}: the {name} hold this cell more than once"))
        if len(dup) > _PROBLEM_LIMIT:
            problems.append(Problem("duplicate", f"... and {len(dup) - _PROBLEM_LIMIT} more duplicated cells in the {name}"))
    fp = "fingerprint" in baseline.columns and "fingerprint" in results.columns
    base = baseline[keys + common + (["fingerprint"] if fp else [])].drop_duplicates(keys)
    res = results[keys + common + (["fingerprint"] if fp else [])].drop_duplicates(keys)
    try:
        merged = base.merge(res, on=keys, how="outer", suffixes=("_base", ""), indicator=True)
    except (ValueError, TypeError) as e:
        problems.append(Problem("unmatched", f"the results and the baseline cannot be matched on {', '.join(keys)} ({e})"))
        return Comparison(n_base, n_res, tuple(keys), varying, tuple(common), problems=tuple(problems))
    missing = tuple(cell_of(r) for _, r in merged[merged["_merge"] == "left_only"].iterrows())
    extra = tuple(cell_of(r) for _, r in merged[merged["_merge"] == "right_only"].iterrows())
    both = merged[merged["_merge"] == "both"].reset_index(drop=True)
    cells = [cell_of(r) for _, r in both.iterrows()]
    methods = list(dict.fromkeys(str(m) for m in baseline["filter"]))
    rows_of = {m: np.array([i for i, c in enumerate(cells) if c.method == m], dtype=int) for m in methods}

    code = {}
    for m in methods:
        sel = rows_of[m]
        if not fp or not len(sel):
            code[m] = "unknown"
            continue
        a, b = both.loc[sel, "fingerprint"], both.loc[sel, "fingerprint_base"]
        known = a.notna() & b.notna()
        code[m] = "changed" if (a[known].astype(str) != b[known].astype(str)).any() else "same" if known.all() else "unknown"

    tols = tuple(tolerance_for(m, tolerances) for m in common)
    changes, summary = [], []
    measured = np.zeros(len(both), dtype=int)
    for metric, tol in zip(common, tols, strict=True):
        a = _numbers(both[metric], metric, "results", problems)
        b = _numbers(both[f"{metric}_base"], metric, "baseline", problems)
        measured += ~np.isnan(b)
        with np.errstate(invalid="ignore"):
            delta = a - b
            held = (a == b) | (np.isnan(a) & np.isnan(b)) | (np.abs(delta) <= tol.value)
        direction = direction_of(metric)
        moved = {m: [] for m in methods}
        for i in np.flatnonzero(~held):
            c = cells[i]
            moved.setdefault(c.method, []).append(CellChange(c.method, metric, c.scenario, c.key, float(b[i]), float(a[i]),
                                                             float(delta[i]), tol.value, _verdict(direction, b[i], a[i])))
        for m in methods:
            sel = rows_of[m]
            finite = sel[np.isfinite(delta[sel])]
            if len(finite) and np.abs(delta[finite]).max() > 0:
                j = finite[np.argmax(np.abs(delta[finite]))]
                largest, at = float(delta[j]), cells[j].scenario
            else:
                largest, at = (0.0 if len(finite) else float("nan")), ""
            mc = sorted(moved[m], key=lambda ch: -abs(ch.change) if not math.isnan(ch.change) else -math.inf)
            changes += mc
            verdicts = [ch.verdict for ch in mc]
            summary.append(MetricSummary(m, metric, direction, tol.value, len(sel), verdicts.count("worse"), verdicts.count("better"),
                                         verdicts.count("changed"), largest, at, code[m]))
    empty = np.flatnonzero(measured == 0)
    for i in empty[:_PROBLEM_LIMIT]:
        c = cells[i]
        problems.append(Problem("unmeasured", f"{c.method} {c.scenario}: every metric of this baseline cell ({', '.join(common)}) "
                                              f"is NaN: nothing was compared"))
    order = {(m, metric): (i, j) for i, m in enumerate(methods) for j, metric in enumerate(common)}
    summary.sort(key=lambda s: order[s.method, s.metric])
    changes.sort(key=lambda ch: order[ch.method, ch.metric])
    if len(empty) > _PROBLEM_LIMIT:
        problems.append(Problem("unmeasured", f"... and {len(empty) - _PROBLEM_LIMIT} more baseline cells with every metric NaN"))
    return Comparison(n_base, n_res, tuple(keys), varying, tuple(common), tols, tuple(summary), tuple(changes), missing, extra,
                      tuple(problems), code)


# -- output --------------------------------------------------------------------------------------
def _num(v, spec: str = ".10g") -> str:
    return "nan" if isinstance(v, float) and math.isnan(v) else format(v, spec)


def _table(headers, rows, right=()) -> list[str]:
    """Aligned lines: two spaces between columns, the columns named in ``right`` right-aligned."""
    widths = [max([len(h)] + [len(r[i]) for r in rows]) for i, h in enumerate(headers)]

    def line(cells):
        out = [c.rjust(w) if h in right else c.ljust(w) for c, w, h in zip(cells, widths, headers, strict=True)]
        return "  " + "  ".join(out).rstrip()

    return [line(headers)] + [line(r) for r in rows]


_BETTER = {"lower": "lower", "higher": "higher", "zero": "near 0", "none": "-"}
_SOURCES = {"study": "study file [tolerances]", "registry": "metric registry default", "diagnostic": "check default (diagnostic)"}


def format_text(cmp: Comparison, *, results: str = "results", baseline: str = "baseline", strict: bool = False,
                accepting: bool = False) -> str:
    """The comparison for a terminal or a CI log: the summary per method x metric, the changed
    cells, missing and extra cells, problems, the tolerances used and their sources, the verdict
    (``accepting``: the results are about to become the baseline, so nothing fails)."""
    out = [f"aliasing check: {results} against the baseline {baseline}: {cmp.baseline_cells} baseline cells, "
           f"{cmp.result_cells} result cells, {len(cmp.metrics)} metrics"
           + (f"; scenarios by {', '.join(cmp.varying)}" if cmp.varying else "")]
    if cmp.summary:
        out += ["", "summary (change = result - baseline; worse/better/changed: beyond tolerance):"]
        rows = [["FAIL" if s.failed else ("none" if not s.compared else "ok"), s.method, s.metric, _BETTER[s.direction], str(s.compared), str(s.worse), str(s.better),
                 str(s.changed), "-" if math.isnan(s.largest_change) else _num(s.largest_change, "+.3g") if s.largest_change else "0",
                 s.largest_at or "-", s.code] for s in cmp.summary]
        out += _table(["", "method", "metric", "better is", "compared", "worse", "better", "changed", "largest change", "at", "code"],
                      rows, right=("compared", "worse", "better", "changed", "largest change"))
    if cmp.changes:
        out += ["", f"changed cells ({len(cmp.changes)} values beyond tolerance):"]
        rows, shown = [], {}
        for ch in cmp.changes:
            k = (ch.method, ch.metric)
            shown[k] = shown.get(k, 0) + 1
            if shown[k] <= DETAIL_LIMIT:
                rows.append([ch.method, ch.metric, ch.scenario, _num(ch.baseline), _num(ch.result), _num(ch.change, "+.3g"),
                             _num(ch.tolerance, ".3g"), ch.verdict])
        out += _table(["method", "metric", "scenario", "baseline", "result", "change", "tolerance", "verdict"], rows,
                      right=("baseline", "result", "change", "tolerance"))
        hidden = {k: n - DETAIL_LIMIT for k, n in shown.items() if n > DETAIL_LIMIT}
        for (m, metric), n in hidden.items():
            out.append(f"  ... and {n} more changed cells of {m} {metric} (--json lists them all)")
    for cells, title in ((cmp.missing, "missing cells (in the baseline, not in the results; they fail)"),
                         (cmp.extra, "extra cells (in the results, not in the baseline; "
                                     + ("they fail with --strict)" if strict else "not checked, --strict fails on them)"))):
        if cells:
            out += ["", f"{title}: {len(cells)}"] + _table(["method", "scenario"], [[c.method, c.scenario] for c in cells])
    if cmp.problems:
        out += ["", f"incomplete comparison ({len(cmp.problems)} problems; they fail):"] + [f"  {p.message}" for p in cmp.problems]
    if cmp.tolerances:
        out += ["", "tolerances (absolute):"]
        out += _table(["column", "tolerance", "from"], [[t.column, _num(t.value, ".3g"), _SOURCES[t.source]
                                                          + (f" (as {t.key})" if t.source == "study" and t.key != t.column else "")]
                                                         for t in cmp.tolerances], right=("tolerance",))
    changed_code = [m for m, c in cmp.code.items() if c == "changed"]
    if changed_code:
        out += ["", f"code changed (fingerprints differ) for: {', '.join(changed_code)}"]
    out.append("")
    if not cmp.failed(strict):
        extra = f"; {len(cmp.extra)} extra cells not checked" if cmp.extra else ""
        out.append(f"aliasing check: passed: all {cmp.baseline_cells} cells of the baseline {baseline} compared and held{extra}")
    else:
        v = [ch.verdict for ch in cmp.changes]
        parts = [f"{v.count('worse')} worse, {v.count('better')} better, {v.count('changed')} changed beyond tolerance"] if v else []
        parts += [f"missing cells: {len(cmp.missing)}"] if cmp.missing else []
        parts += [f"extra cells (--strict): {len(cmp.extra)}"] if strict and cmp.extra else []
        parts += [f"problems: {len(cmp.problems)}"] if cmp.problems else []
        out.append(f"aliasing check: {'accepted by --update-baseline' if accepting else 'FAILED (exit 1)'}: {'; '.join(parts)}")
        if v.count("better") and not accepting:
            out.append("  an improvement fails too (a baseline pins numbers): if it is meant, accept the new numbers with "
                       "`aliasing check RESULTS --baseline FILE --update-baseline`")
    return "\n".join(out)


def junit_xml(cmp: Comparison, strict: bool = False) -> str:
    """JUnit XML: a testsuite ``metrics`` with one testcase per method x metric (classname the
    method, name the metric), failing with its changed cells; a testsuite ``completeness`` with the
    testcases ``missing cells``, ``extra cells`` (failing only with ``strict``) and ``comparison``
    (the problems)."""
    import xml.etree.ElementTree as ET

    root = ET.Element("testsuites", name="aliasing check")
    suite = ET.SubElement(root, "testsuite", name="metrics")
    failures = skipped = 0
    for s in cmp.summary:
        tc = ET.SubElement(suite, "testcase", classname=s.method, name=s.metric, time="0")
        if s.failed:
            failures += 1
            cells = [ch for ch in cmp.changes if ch.method == s.method and ch.metric == s.metric]
            f = ET.SubElement(tc, "failure", type="changed", message=f"{len(cells)} of {s.compared} cells beyond tolerance "
                              f"{s.tolerance:.3g}: {s.worse} worse, {s.better} better, {s.changed} changed (code {s.code})")
            f.text = "\n".join(f"{ch.verdict}: {ch.scenario}: {_num(ch.baseline)} -> {_num(ch.result)} (change {_num(ch.change, '+.3g')})"
                               for ch in cells)
        elif s.compared == 0:
            skipped += 1
            ET.SubElement(tc, "skipped", message="no cell of this method compared (missing from the results)")
    suite.set("tests", str(len(cmp.summary)))
    suite.set("failures", str(failures))
    suite.set("skipped", str(skipped))
    suite.set("errors", "0")
    comp = ET.SubElement(root, "testsuite", name="completeness", tests="3", errors="0", skipped="0")
    cases = (("missing cells", cmp.missing, True), ("extra cells", cmp.extra, strict))
    n_fail = 0
    for name, cells, fails in cases:
        tc = ET.SubElement(comp, "testcase", classname="completeness", name=name, time="0")
        text = "\n".join(f"{c.method} {c.scenario}" for c in cells)
        if cells and fails:
            n_fail += 1
            ET.SubElement(tc, "failure", type=name.replace(" ", "-"), message=f"{len(cells)} {name}").text = text
        elif cells:
            ET.SubElement(tc, "system-out").text = text
    tc = ET.SubElement(comp, "testcase", classname="completeness", name="comparison", time="0")
    if cmp.problems:
        n_fail += 1
        ET.SubElement(tc, "failure", type="incomplete", message=f"{len(cmp.problems)} problems").text = "\n".join(
            p.message for p in cmp.problems)
    comp.set("failures", str(n_fail))
    root.set("tests", str(len(cmp.summary) + 3))
    root.set("failures", str(failures + n_fail))
    ET.indent(root)
    return ET.tostring(root, encoding="unicode", xml_declaration=True) + "\n"


# -- the baseline --------------------------------------------------------------------------------
def results_csv(results) -> Path:
    """The results table a results directory or CSV path names."""
    p = Path(results)
    return p / "results.csv" if p.is_dir() else p


def check_baseline_target(results, baseline) -> Path:
    """Refuse, before any work, a baseline path that cannot take the results' table: a folder, or
    the results' own file. Returns the baseline path."""
    from aliasing.atomic import check_output
    from aliasing.errors import OutputError

    src, dst = results_csv(results), Path(baseline)
    if dst.is_dir():
        raise OutputError(f"--baseline {str(dst)!r} is a folder; --update-baseline writes a CSV file: give one such as "
                          f"studies/baselines/NAME.csv")
    if dst.exists() and src.exists() and os.path.samefile(src, dst):
        raise OutputError(f"--baseline {str(dst)!r} is the results' own table; --update-baseline copies it elsewhere: give "
                          f"another file such as studies/baselines/NAME.csv")
    return check_output(dst, "--baseline")


def write_baseline(results, baseline, table=None) -> Path:
    """Write the results' ``results.csv`` to ``baseline`` atomically (the bytes as they are), after
    refusing a target `check_baseline_target` refuses and results that could not pass against
    themselves (no cells, duplicated cells, every metric NaN). ``table``: the results already
    loaded. Returns the baseline path."""
    from aliasing.atomic import write_atomic
    from aliasing.errors import ResultsError
    from aliasing.study.runner import load_results

    dst = check_baseline_target(results, baseline)
    src = results_csv(results)
    table = load_results(results) if table is None else table
    own = compare(table, table)
    if own.failed():
        why = own.problems[0].message if own.problems else "it does not match itself"
        raise ResultsError(f"{str(src)!r} cannot be a baseline: {why}; re-run the study to rewrite it")
    write_atomic(dst, src.read_text(encoding="utf-8"))
    tol = {col: tolerance_for(col, load_tolerances(Path(results) if Path(results).is_dir() else Path(results).parent)).value
           for col in CHECKED}
    write_atomic(pinned_path(dst), json.dumps(tol, indent=1, sort_keys=True) + "\n")  # the check of this baseline, pinned with it
    return dst
