"""`aliasing check` and `aliasing.study.check` on constructed tables (no study runs)."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import numpy as np
import pandas as pd
import pytest

from aliasing.cli import main
from aliasing.metrics import METRICS
from aliasing.study.check import DIAGNOSTIC_TOLERANCE, compare, format_text, junit_xml, tolerance_for

FILTERS = ("bilinear", "trilinear")
METRIC_COLS = ("rmse", "psnr", "blur_magnified", "mean_lod")


def table() -> pd.DataFrame:
    """2 filters x distance {4, 8} x obliquity {0, 75}, rotation fixed at 0."""
    rows = []
    for f in FILTERS:
        for d in (4.0, 8.0):
            for o in (0.0, 75.0):
                rows.append({"distance": d, "obliquity": o, "rotation": 0.0, "filter": f, "method": f,
                             "rmse": 0.05 + d / 1000 + o / 10000, "psnr": 25.0 + d, "blur_magnified": 0.1, "mean_lod": d / 4})
    return pd.DataFrame(rows)


def at(df, f, d, o):
    return (df["filter"] == f) & (df["distance"] == d) & (df["obliquity"] == o)


def one_change(cmp):
    assert len(cmp.changes) == 1, cmp.changes
    return cmp.changes[0]


def summary_of(cmp, method, metric):
    (s,) = [s for s in cmp.summary if s.method == method and s.metric == metric]
    return s


def test_identical_tables_pass_and_scenarios_name_only_the_varying_axes():
    cmp = compare(table(), table())
    assert not cmp.failed() and cmp.exit_code() == 0
    assert cmp.varying == ("distance", "obliquity")
    assert len(cmp.summary) == len(FILTERS) * len(METRIC_COLS)
    assert all(s.compared == 4 and s.largest_change == 0 for s in cmp.summary)
    assert "compared and held" in format_text(cmp)


def test_an_improvement_is_reported_as_better_and_still_fails():
    res = table()
    res.loc[at(res, "trilinear", 8.0, 75.0), "rmse"] -= 0.01
    cmp = compare(res, table())
    ch = one_change(cmp)
    assert (ch.verdict, ch.method, ch.metric, ch.scenario) == ("better", "trilinear", "rmse", "distance=8 obliquity=75")
    assert ch.change == pytest.approx(-0.01)
    s = summary_of(cmp, "trilinear", "rmse")
    assert (s.better, s.worse, s.largest_at) == (1, 0, "distance=8 obliquity=75") and s.largest_change == pytest.approx(-0.01)
    assert cmp.failed() and cmp.exit_code() == 1
    text = format_text(cmp)
    assert "FAILED (exit 1): 0 worse, 1 better" in text and "--update-baseline" in text
    assert "rotation=" not in text  # a constant axis is not part of the scenario


@pytest.mark.parametrize("delta, verdict", [(-0.5, "worse"), (+0.5, "better")])
def test_psnr_is_better_higher(delta, verdict):
    res = table()
    res.loc[at(res, "bilinear", 4.0, 0.0), "psnr"] += delta
    cmp = compare(res, table())
    assert one_change(cmp).verdict == verdict
    assert cmp.failed()


@pytest.mark.parametrize("value, verdict", [(-0.05, "better"), (0.2, "worse"), (-0.1, "changed")])
def test_blur_magnified_is_better_near_zero(value, verdict):
    res = table()
    res.loc[at(res, "bilinear", 4.0, 0.0), "blur_magnified"] = value
    assert METRICS["blur_magnified"].direction == "zero" and METRICS["blur"].direction == "lower"
    assert one_change(compare(res, table())).verdict == verdict


def test_a_diagnostic_has_no_better_direction_and_nan_is_a_change():
    res = table()
    res.loc[at(res, "bilinear", 4.0, 0.0), "mean_lod"] += 1
    res.loc[at(res, "trilinear", 4.0, 0.0), "rmse"] = np.nan
    cmp = compare(res, table())
    assert sorted((c.metric, c.verdict) for c in cmp.changes) == [("mean_lod", "changed"), ("rmse", "changed")]


def test_registry_tolerance_applies_and_is_shown_with_its_source():
    res = table()
    res.loc[at(res, "bilinear", 4.0, 0.0), "psnr"] += 5e-7  # within psnr's registry 1e-6
    res.loc[at(res, "bilinear", 4.0, 0.0), "rmse"] += 5e-7  # beyond rmse's registry 1e-9
    cmp = compare(res, table(), {})
    assert [c.metric for c in cmp.changes] == ["rmse"]
    tol = {t.column: t for t in cmp.tolerances}
    assert (tol["psnr"].value, tol["psnr"].source) == (METRICS["psnr"].tolerance, "registry")
    assert (tol["mean_lod"].value, tol["mean_lod"].source) == (DIAGNOSTIC_TOLERANCE, "diagnostic")
    text = format_text(cmp)
    assert "psnr" in text and "metric registry default" in text and "check default (diagnostic)" in text
    # the study's own tolerance wins, and a suffixed column takes its metric's
    cmp = compare(res, table(), {"rmse": 1e-6})
    assert not cmp.failed()
    assert {t.column: t.source for t in cmp.tolerances}["rmse"] == "study"
    t = tolerance_for("rmse_edges", {"rmse": 1e-6})
    assert (t.value, t.source, t.key) == (1e-6, "study", "rmse")
    t = tolerance_for("rmse_edges", {"rmse": 1e-6, "rmse_edges": 1e-3})
    assert (t.value, t.key) == (1e-3, "rmse_edges")
    assert tolerance_for("psnr_edges", {}).value == METRICS["psnr"].tolerance


def test_missing_cells_fail_and_extra_cells_only_with_strict():
    base = table()
    res = base[~at(base, "trilinear", 8.0, 75.0)]
    cmp = compare(res, base)
    assert [(c.method, c.scenario) for c in cmp.missing] == [("trilinear", "distance=8 obliquity=75")]
    assert not cmp.changes and not cmp.problems and cmp.failed()
    cmp = compare(base, res)
    assert [(c.method, c.scenario) for c in cmp.extra] == [("trilinear", "distance=8 obliquity=75")]
    assert not cmp.missing and not cmp.failed() and cmp.failed(strict=True)
    text = format_text(cmp)
    assert "extra cells (in the results, not in the baseline" in text and "passed" in text
    assert "missing cells" not in text


def test_incomplete_comparisons_still_refuse():
    base = table()
    for res, b, kind in (
        (base, base.iloc[:0], "empty-baseline"),
        (base, base.drop(columns=["filter"]), "not-results"),
        (base.drop(columns=["distance"]), base, "key-columns"),
        (base.drop(columns=["psnr"]), base, "metric-columns"),
        (base, base.drop(columns=["psnr"]), "metric-columns"),
        (base.drop(columns=list(METRIC_COLS)), base, "no-common-metric"),
        (pd.concat([base, base.iloc[:1]]), base, "duplicate"),
        (base, pd.concat([base, base.iloc[:1]]), "duplicate"),
        (base, base.assign(**{c: np.nan for c in METRIC_COLS}), "unmeasured"),
    ):
        cmp = compare(res, b)
        assert kind in [p.kind for p in cmp.problems], (kind, cmp.problems)
        assert cmp.failed()


def test_fingerprints_say_whose_code_changed_and_never_fail_alone():
    base = table().assign(fingerprint="aa")
    res = base.copy()
    res.loc[res["filter"] == "trilinear", "fingerprint"] = "bb"
    cmp = compare(res, base)
    assert cmp.code == {"bilinear": "same", "trilinear": "changed"} and not cmp.failed()
    assert {s.code for s in cmp.summary if s.method == "trilinear"} == {"changed"}
    assert "code changed (fingerprints differ) for: trilinear" in format_text(cmp)
    assert set(compare(table(), base).code.values()) == {"unknown"}


def _write(tmp_path, name, df, tolerances=None):
    d = tmp_path / name
    d.mkdir()
    df.to_csv(d / "results.csv", index=False)
    if tolerances is not None:
        (d / "study.json").write_text(json.dumps({"tolerances": tolerances}))
    return d


def _moved(tmp_path):
    base = table()
    res = base.copy()
    res.loc[at(res, "trilinear", 8.0, 75.0), "rmse"] -= 0.01  # better
    res.loc[at(res, "bilinear", 4.0, 0.0), "psnr"] = np.inf  # better, to infinity
    res.loc[at(res, "bilinear", 4.0, 75.0), "rmse"] = np.nan  # changed
    res = res[~at(res, "trilinear", 4.0, 0.0)]  # missing
    b = tmp_path / "base.csv"
    base.to_csv(b, index=False)
    return _write(tmp_path, "res", res), b


def _refuse_constant(name):
    raise ValueError(f"not strict JSON: {name}")


def test_json_is_strict_and_whole(tmp_path, capsys):
    res, base = _moved(tmp_path)
    assert main(["check", str(res), "--baseline", str(base), "--json"]) == 1
    out = capsys.readouterr()
    d = json.loads(out.out, parse_constant=_refuse_constant)
    assert d["failed"] and d["exit_code"] == 1
    assert {(c["method"], c["metric"], c["verdict"]) for c in d["changes"]} == {
        ("trilinear", "rmse", "better"), ("bilinear", "psnr", "better"), ("bilinear", "rmse", "changed")}
    nan_change = [c for c in d["changes"] if c["verdict"] == "changed"][0]
    assert nan_change["result"] is None and nan_change["change"] is None
    assert [c["scenario"] for c in d["missing"]] == ["distance=4 obliquity=0"]
    assert {t["column"]: t["source"] for t in d["tolerances"]}["rmse"] == "registry"
    assert "summary" in out.err  # the text goes to stderr, the JSON alone to stdout


def test_junit_has_one_testcase_per_method_and_metric(tmp_path, capsys):
    res, base = _moved(tmp_path)
    junit = tmp_path / "ci" / "check.xml"
    assert main(["check", str(res), "--baseline", str(base), "--junit", str(junit)]) == 1
    capsys.readouterr()
    root = ET.parse(junit).getroot()
    suite = root.find("testsuite[@name='metrics']")
    cases = {(tc.get("classname"), tc.get("name")): tc for tc in suite.iter("testcase")}
    assert set(cases) == {(f, m) for f in FILTERS for m in METRIC_COLS}
    failed = {k for k, tc in cases.items() if tc.find("failure") is not None}
    assert failed == {("trilinear", "rmse"), ("bilinear", "psnr"), ("bilinear", "rmse")}
    assert "distance=8 obliquity=75" in cases["trilinear", "rmse"].find("failure").text
    assert suite.get("tests") == str(len(cases)) and suite.get("failures") == "3"
    missing = root.find("testsuite[@name='completeness']/testcase[@name='missing cells']")
    assert missing.find("failure") is not None
    # nothing moved: no failure anywhere
    cmp = compare(table(), table())
    assert ET.fromstring(junit_xml(cmp)).findall(".//failure") == []


def test_update_baseline_accepts_new_numbers(tmp_path, capsys):
    res, base = _moved(tmp_path)
    assert main(["check", str(res), "--baseline", str(base), "--update-baseline"]) == 0
    err = capsys.readouterr().err
    assert "better" in err and "accepted by --update-baseline" in err and "written from" in err
    assert base.read_text() == (res / "results.csv").read_text()
    assert main(["check", str(res), "--baseline", str(base)]) == 0
    assert "compared and held" in capsys.readouterr().err
    # a first baseline: nothing to compare, written
    new = tmp_path / "baselines" / "new.csv"
    assert main(["check", str(res), "--baseline", str(new), "--update-baseline"]) == 0
    assert main(["check", str(res), "--baseline", str(new)]) == 0
    capsys.readouterr()


def test_update_baseline_refuses_the_results_own_file_and_bad_results(tmp_path, capsys):
    res = _write(tmp_path, "res", table())
    before = (res / "results.csv").read_text()
    for target in (res / "results.csv", res):
        assert main(["check", str(res), "--baseline", str(target), "--update-baseline"]) == 2
        err = capsys.readouterr().err
        assert "--baseline" in err and len(err.strip().splitlines()) == 1, err
    assert (res / "results.csv").read_text() == before
    dup = _write(tmp_path, "dup", pd.concat([table(), table().iloc[:1]]))
    assert main(["check", str(dup), "--baseline", str(tmp_path / "b.csv"), "--update-baseline"]) == 2
    assert "cannot be a baseline" in capsys.readouterr().err and not (tmp_path / "b.csv").exists()


def test_study_tolerances_are_read_from_study_json(tmp_path, capsys):
    base = table()
    res = base.copy()
    res["rmse"] += 5e-7
    b = tmp_path / "base.csv"
    base.to_csv(b, index=False)
    assert main(["check", str(_write(tmp_path, "loose", res, {"rmse": 1e-6})), "--baseline", str(b)]) == 0
    assert "study file [tolerances]" in capsys.readouterr().err
    assert main(["check", str(_write(tmp_path, "tight", res, {})), "--baseline", str(b)]) == 1
    capsys.readouterr()


def test_the_baseline_pins_its_tolerances_and_the_results_cannot_loosen_them(tmp_path, capsys):
    res = _write(tmp_path, "res", table(), tolerances={"rmse": 1e-6})
    base = tmp_path / "b" / "base.csv"
    assert main(["check", str(res), "--baseline", str(base), "--update-baseline"]) == 0
    pinned = json.loads((tmp_path / "b" / "base.tolerances.json").read_text())
    assert pinned["rmse"] == 1e-6 and pinned["psnr"] == 1e-6  # the study's, and the registry's default for the rest
    moved = table()
    moved["rmse"] = moved["rmse"] * 1.5
    loose = _write(tmp_path, "loose", moved, tolerances={"rmse": 1e9})  # a change that also loosens its own check
    capsys.readouterr()
    assert main(["check", str(loose), "--baseline", str(base)]) == 1
    err = capsys.readouterr().err
    assert "loosens the tolerance of rmse from 1e-06" in err and "pinned with the baseline" in err
    assert "rmse" in err and "worse" in err  # and compared with the pinned tolerance
    assert main(["check", str(res), "--baseline", str(base)]) == 0  # the same tolerances: held


def test_a_missing_baseline_says_how_to_take_one(tmp_path, capsys):
    res = _write(tmp_path, "res", table())
    assert main(["check", str(res), "--baseline", str(tmp_path / "nope.csv")]) == 2
    err = capsys.readouterr().err
    assert "no baseline at" in err and "--update-baseline" in err and len(err.strip().splitlines()) == 1
