"""What the report says, checked against small synthetic results tables whose numbers are chosen
so that every ratio, winner and tie is known by hand (no rendering): regimes, means over common
scenarios, winners within the aliasing margin, ties, the cost of the winner against the next
cheaper method on the Pareto front, rotation reversals, storage and undefined cells. Method names
include a peer with a colon (``gl:trilinear``): nothing may depend on a name being a filter."""

import math

import numpy as np
import pandas as pd
import pytest

from aliasing.report.findings import findings, fmt_ratio
from aliasing.study import analysis as A

AXES = dict(texture_size=64, checks=8, resolution=32)


def table(cells):
    """A results table from (method, distance, obliquity, rotation, aliasing_error, blur, rmse,
    time in ms[, storage_ratio, notes]) tuples."""
    rows = []
    for c in cells:
        m, d, o, r, ae, bl, rm, t = c[:8]
        rows.append({"filter": m, "method": m, "distance": float(d), "obliquity": float(o), "rotation": float(r), **AXES,
                     "aliasing_error": ae, "blur": bl, "rmse": rm, "time_shade_s": t / 1e3,
                     "storage_ratio": c[8] if len(c) > 8 else 1.0, "notes": c[9] if len(c) > 9 else np.nan})
    return pd.DataFrame(rows)


def test_regimes_follow_the_stated_thresholds():
    assert [A.regime_of(o) for o in (0, 29.9, 30, 74.9, 75, 89, 90)] == ["facing", "facing", "oblique", "oblique", "grazing",
                                                                         "grazing", "grazing"]
    rule = A.regime_rule()
    # the rule states each threshold and the footprint elongation 1/cos(t) it stands for
    assert "30°" in rule and "75°" in rule and f"{1 / math.cos(math.radians(75)):.2g}" in rule


def test_method_means_are_over_the_scenarios_every_method_has():
    # scenario 2 has no value for y: both means are over scenario 1 only
    df = table([("x", 2, 0, 0, 0.1, 0, 0, 1), ("y", 2, 0, 0, 0.2, 0, 0, 1), ("x", 4, 0, 0, 0.5, 0, 0, 1), ("y", 4, 0, 0, np.nan, 0, 0, 1),
                ("reference", 2, 0, 0, 0.0, 0, 0, 1)])
    means, n = A.method_means(df, "aliasing_error")
    assert n == 1 and means.to_dict() == {"x": 0.1, "y": 0.2}
    # nothing measured anywhere: NaN for every method, never 0
    none = A.method_means(df.assign(aliasing_error=np.nan), "aliasing_error")[0]
    assert none.isna().all()


def test_best_of_names_ties_within_the_stated_tolerance():
    w = A.best_of(pd.Series({"a": 0.100, "b": 0.104, "c": 0.2}))
    assert w.names == ("a", "b") and w.tie  # 0.004 <= 5% of 0.100
    assert A.best_of(pd.Series({"a": 0.100, "b": 0.106})).names == ("a",)  # 0.006 > 5%
    # a signed measure whose ideal is 0: |score|, with the absolute tolerance near 0
    z = A.best_of(pd.Series({"a": -0.001, "b": 0.0025, "c": 0.3}), "zero")
    assert z.names == ("a", "b")
    assert A.best_of(pd.Series({"a": 0.90, "b": 0.95}), "higher").names == ("b",)
    assert A.best_of(pd.Series({"a": np.nan})) is None


def test_eligible_is_the_stated_margin_of_the_best_aliasing_error():
    f, a = A.ALIAS_MARGIN
    best = 0.02
    limit = f * best + a
    s = pd.Series({"a": best, "b": limit, "c": limit + 1e-6, "d": np.nan})
    assert A.eligible(s) == (("a", "b"), True)
    assert A.eligible(pd.Series({"a": np.nan, "b": np.nan})) == (("a", "b"), False)


def grazing_table():
    """Two grazing obliquities. At 89: "alias" is fastest and has the least blur (it keeps all the
    detail, aliased) but aliases; "gl:trilinear" (a peer) and "mid" are on the front;
    "slowbad" is slower than mid and worse, off the front; "best" has the least aliasing error."""
    cells = []
    for o in (80, 89):
        k = 1.0 if o == 89 else 2.0  # at 80 the errors are twice those at 89 (ratios unchanged)
        cells += [("alias", 4, o, 0, 0.44 * k, 0.0004, 0.30, 0.5),
                  ("gl:trilinear", 4, o, 0, 0.20 * k, 0.30, 0.15, 1.0),
                  ("mid", 4, o, 0, 0.11 * k, 0.25, 0.10, 2.5),
                  ("slowbad", 4, o, 0, 0.30 * k, 0.40, 0.20, 5.0),
                  ("best", 4, o, 0, 0.025 * k, 0.18, 0.03, 9.0),
                  ("reference", 4, o, 0, 0.0, 0.0, 0.0, 30.0)]
    return table(cells)


def test_least_blur_is_only_among_methods_within_the_aliasing_margin():
    rows = {r["obliquity"]: r for r in A.group_summary(grazing_table())}
    r = rows[89.0]
    assert r["aliasing"].names == ("best",)
    assert r["eligible"] == ("best",)  # 1.5 x 0.025 + 0.02 = 0.0575 < mid's 0.11
    assert r["blur"].name == "best" and r["rmse"].name == "best" and r["fastest"].name == "best"
    # the raw least-blur winner is named as excluded, with its aliasing error against the best's
    margin = [f for f in findings(grazing_table()) if f.kind == "margin" and f.data["obliquity"] == 89.0 and f.data["metric"] == "blur"]
    assert len(margin) == 1 and margin[0].data["excluded"] == "alias" and margin[0].data["winner"] == "best"
    assert f"its aliasing error is 0.440, {fmt_ratio(0.44 / 0.025)} that of best" in margin[0].text


def test_cost_against_the_next_cheaper_method_on_the_front():
    df = grazing_table()
    steps = {s["obliquity"]: s for s in A.cost_steps(df)}
    s = steps[89.0]
    assert s["front"] == ["alias", "gl:trilinear", "mid", "best"]  # slowbad is off the front
    assert s["winner"] == "best" and s["next"] == "mid"
    assert s["error_ratio"] == pytest.approx(0.11 / 0.025) and s["time_ratio"] == pytest.approx(9.0 / 2.5)
    text = next(f.text for f in findings(df) if f.kind == "winner")
    # 0.11 / 0.025 = 4.4, 9 / 2.5 = 3.6: the sentence, from the table
    assert "at 89° best has 4.4x less aliasing error than mid for 3.6x the shading time" in text
    assert "at 80° best has 4.4x less aliasing error than mid for 3.6x the shading time" in text
    assert text.startswith("Grazing (80°, 89°; 2 scenarios): best has the least aliasing error (mean "
                           f"{(0.025 + 0.050) / 2:.3f})")


def test_a_tie_for_the_least_error_is_named_and_the_cheaper_one_compared():
    df = table([("fast", 4, 80, 0, 0.30, 0.1, 0.2, 1.0), ("a", 4, 80, 0, 0.050, 0.1, 0.05, 3.0), ("b", 4, 80, 0, 0.051, 0.1, 0.05, 6.0)])
    s = A.cost_steps(df)[0]
    assert s["winner"] == "a" and s["tied"] == ("b",) and s["next"] == "fast"
    text = next(f.text for f in findings(df) if f.kind == "winner")
    assert "a and b tie for the least aliasing error (0.050, 0.051)" in text
    assert f"a (tied with b) has {fmt_ratio(0.30 / 0.050)} less aliasing error than fast for {fmt_ratio(3.0)} the shading time" in text


def test_rotation_that_takes_an_advantage_away_is_found():
    cells = []
    for r, (a_err, b_err) in ((0, (0.05, 0.10)), (30, (0.10, 0.101))):
        cells += [("axis", 4, 80, r, a_err, 0.1, 0.1, 3.0), ("gl:trilinear", 4, 80, r, b_err, 0.1, 0.1, 1.0),
                  ("axis", 4, 60, r, 0.05, 0.1, 0.1, 3.0), ("gl:trilinear", 4, 60, r, 0.08, 0.1, 0.1, 1.0)]
    rev = A.rotation_reversals(table(cells))
    assert len(rev) == 1
    r = rev[0]
    assert (r["a"], r["b"], r["rotation"]) == ("axis", "gl:trilinear", 30.0)
    assert [o for o, _ in r["beats"]] == [60.0, 80.0] and [o for o, _ in r["lost"]] == [80.0] and [o for o, _ in r["kept"]] == [60.0]
    text = next(f.text for f in findings(table(cells)) if f.kind == "rotation")
    assert "axis has less aliasing error than gl:trilinear" in text
    assert "80° (2.0x less)" in text and "takes that away at 80° (1.01x)" in text and f"leaves it at 60° ({fmt_ratio(0.08 / 0.05)})" in text
    # a single rotation: nothing to say
    assert A.rotation_reversals(table([c for c in cells if c[3] == 0])) == []


def test_storage_sentence_states_measured_ratios_and_declared_closed_forms():
    df = table([("trilinear", 4, 60, 0, 0.1, 0.1, 0.1, 1.0, 4 / 3), ("gl:trilinear", 4, 60, 0, 0.1, 0.1, 0.1, 1.0, 4 / 3),
                ("point", 4, 60, 0, 0.4, 0.1, 0.1, 0.2, 1.0)])
    f = next(f for f in findings(df) if f.kind == "storage")
    # the registered filter's descriptor gives its closed form; the peer has none to give
    assert "1.000x (closed form 1): point" in f.text
    assert "1.333x (closed form 4/3): trilinear" in f.text and "1.333x: gl:trilinear" in f.text


def test_undefined_cells_are_counted_and_placed():
    why = "aliasing_error: NaN, no under-sampled pixel (every check is wider than a pixel)"
    df = table([(m, d, 0, 0, np.nan if d < 8 else 0.1, 0.1, 0.1, 1.0, 1.0, why if d < 8 else np.nan) for m in ("x", "y")
                for d in (2, 4, 8)] + [(m, 2, 60, 0, 0.1, 0.1, 0.1, 1.0) for m in ("x", "y")])
    f = next(f for f in findings(df) if f.kind == "blank")
    assert f.data == {"metric": "aliasing_error", "n": 2}
    assert f.text.startswith("Aliasing error is undefined in 2 of 4 scenarios, at 0° distances 2, 4: no under-sampled pixel")
    assert A.undefined_why(why, "aliasing_error").startswith("no under-sampled pixel") and A.undefined_why(why, "blur") is None


def test_showcase_is_the_most_oblique_plane_where_methods_spread_most():
    df = table([("x", 2, 89, 0, 0.10, 0, 0, 1), ("y", 2, 89, 0, 0.05, 0, 0, 1),   # ratio 2
                ("x", 8, 89, 0, 0.40, 0, 0, 1), ("y", 8, 89, 0, 0.0, 0, 0, 1),    # ratio 0.40 / floor 0.001 = 400
                ("x", 8, 60, 0, 0.90, 0, 0, 1), ("y", 8, 60, 0, 0.0001, 0, 0, 1)])  # larger, but not the most oblique
    scenario, rule, spread = A.showcase_scenario(df)
    assert (scenario["distance"], scenario["obliquity"]) == (8.0, 89.0)
    assert spread == {"metric": "aliasing_error", "worst": "x", "best": "y", "ratio": pytest.approx(0.40 / A.SHOWCASE_FLOOR)}
    assert "most oblique" in rule and isinstance(scenario["texture_size"], int)


def test_blank_places_leave_out_axes_that_follow_from_the_texture():
    """A fixed texture's rows carry texture_size and checks 0: the texture's name says it all."""
    why = "blur: NaN, no resolvable pixel (no cell is 2 pixels wide)"
    df = pd.concat([table([(m, d, 0, 0, 0.1, np.nan if tex == "brick" else 0.1, 0.1, 1.0, 1.0, why if tex == "brick" else np.nan)
                           for m in ("x", "y") for d in (2, 4)]).assign(texture=tex, texture_size=size, checks=checks)
                    for tex, size, checks in (("checker", 64, 8), ("brick", 0, 0))])
    f = next(f for f in findings(df) if f.kind == "blank")
    assert f.text.startswith("Blur is undefined in 2 of 4 scenarios, at 0° distances 2 (texture brick only), 4 (texture brick only)")
