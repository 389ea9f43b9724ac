"""Self-contained HTML comparison reports of a study's results (Jinja2 + matplotlib).

`write_report(results_dir, out_html)` reads ``results.csv`` and ``study.json``, draws every figure
(also saved beside the page as PNG and SVG, in ``<name>_figures/``), and writes one HTML file with
everything embedded (no network needed to view it). It opens with findings in words generated from
the table (`aliasing.report.findings`), then shows one showcase scenario chosen by a stated rule
and rendered large (`aliasing.report.showcase`: frames, the crop where the methods differ most,
difference and diagnostic maps, the 3D footprint views), the winners per obliquity (single-metric
winners only among methods within the aliasing margin, ties named), accuracy against time per
viewing regime with its Pareto fronts, and the sweep's figures, where a metric with nothing to
measure is a hatched n/a, never 0. The table's numbers are read by `aliasing.study.analysis`;
methods are the table's labels, so peers and frames made elsewhere join every table.
"""

from __future__ import annotations

import base64
import importlib
import inspect
import json
import re
import time
from pathlib import Path

import numpy as np

from aliasing.errors import ReportError
from aliasing.filters import DEFAULT_MIP, get_descriptor

__all__ = ["write_report", "ReportError"]


REQUIRED_METRICS = ("aliasing_error", "blur", "rmse")


def _doc_parts(module) -> dict:
    """Summary, notes and references of a module docstring (numpydoc sections)."""
    doc = inspect.getdoc(module) or ""
    summary = doc.split("\n\n")[0].replace("\n", " ")
    notes = re.search(r"Notes\n-----\n(.*?)(\n\w[\w ]*\n-{3,}|\Z)", doc, re.S)
    refs = re.search(r"References\n----------\n(.*)", doc, re.S)
    return {"summary": summary, "notes": notes.group(1).strip() if notes else "",
            "references": [re.sub(r"^\.\. \[\d+\] ", "", r.strip()).replace("\n   ", " ") for r in re.split(r"\n(?=\.\. \[)", refs.group(1).strip())] if refs else []}


#: The showcase's background: the scene files' display grey.
REPORT_BACKGROUND = (0.18, 0.18, 0.18)
#: The colour figure's sRGB checker (texels, checks per side) where the showcase's texture is no checker.
ABLATION_CHECKER = (256, 16)


def _showcase_scene_data(study, scenario) -> dict:
    """The showcase as a scene mapping (`aliasing.study.cells.scenario_data`, the study's one
    scenario builder) at the showcase's resolution: one description for the frames, the maps and
    the 3D views (which render it in a child process, so it must travel as data)."""
    from aliasing.report.showcase import SHOWCASE_MIN_RESOLUTION
    from aliasing.study.cells import scenario_data

    res = max(SHOWCASE_MIN_RESOLUTION, int(scenario.get("resolution", 0)))
    return scenario_data(study["scene"], scenario, resolution=res, background=REPORT_BACKGROUND, textures=study.get("textures"))


def _extra_frames(show, scenario):
    """The interpolation and colour figures' frames, on the showcase's camera and fragments."""
    import dataclasses

    from aliasing.filters import FilterOptions
    from aliasing.geometry import checker_plane
    from aliasing.render import render
    from aliasing.texture import checkerboard

    scene, frags = show.scene, show.fragments
    cam = scene.camera
    # perspective against affine interpolation, coarse and refined meshes
    persp = {}
    for label, interp, sub in (("perspective, 2 triangles", "perspective", 1), ("affine, 2 triangles", "affine", 1),
                               ("affine, 8x8 quads", "affine", 8), ("affine, 32x32 quads", "affine", 32)):
        # a plane wholly in front of the eye (depth 1.3 to 10.7: ratio 8), so no near-plane cut
        m2 = checker_plane(cam, size=10.0, repeats=5.0, distance=6.0, obliquity=70.0, rotation=0.0, subdivisions=sub)
        plane = dataclasses.replace(scene, objects=[dataclasses.replace(scene.objects[0], mesh=m2)])
        persp[label] = render(plane, filter_name=DEFAULT_MIP, interpolation=interp, options=FilterOptions()).image
    # linear-light against encoded-space MIP averaging, on an sRGB black/white checker (the
    # scenario's, or ABLATION_CHECKER's where the showcase shows a fixed texture)
    size, checks = int(scenario.get("texture_size") or 0), int(scenario.get("checks") or 0)
    if not (size and checks):
        size, checks = ABLATION_CHECKER
    srgb = dataclasses.replace(scene, textures={scene.objects[0].texture: checkerboard(size, checks, encoding="srgb")})
    abl = {}
    far = frags.mask.copy()
    rows = np.nonzero(frags.mask.any(axis=1))[0]
    far[rows[min(len(rows) - 1, 12)]:] = False
    for label, lin in (("averaged in linear light", True), ("averaged in sRGB-encoded values", False)):
        img = render(srgb, filter_name=DEFAULT_MIP, options=FilterOptions(linear_light=lin), fragments=frags).image
        abl[f"{label}\nfar rows: {img[far][:, 0].mean():.3f} linear"] = img
    return persp, abl


def _winner_text(w, fmt=lambda v: f"{v:.3f}") -> str:
    """A summary cell: the winner and its score, or the tied methods and theirs, or n/a."""
    if w is None:
        return "n/a (nothing to measure)"
    if w.tie:
        return "tie: " + ", ".join(f"{n} {fmt(v)}" for n, v in zip(w.names, w.values))
    return f"{w.name} {fmt(w.values[0])}"


def _img(png: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(png).decode()


def write_report(results_dir, out_html) -> Path:
    """Write the HTML report of ``results_dir`` to ``out_html`` (figures beside it)."""
    import jinja2

    from aliasing.report import figures as F
    from aliasing.study.analysis import pareto_table
    from aliasing.study.runner import load_results

    from aliasing.atomic import atomic_dir, atomic_path, check_output

    t0 = time.perf_counter()
    results_dir, out = Path(results_dir), Path(out_html)
    if out.suffix.lower() != ".html":
        raise ReportError(f"-o/--output must be an .html file, got {str(out)!r}")
    df = load_results(results_dir)
    study = _read_study(results_dir)
    _load_study_plugins(study)
    _check_table(df, results_dir)
    check_output(out, "-o/--output")
    figdir = out.parent / f"{out.stem}_figures"
    if figdir.exists() and not figdir.is_dir():
        raise ReportError(f"{str(figdir)!r} (where the figures go) is a file; move it or choose another -o/--output")
    # figures go to a temporary folder swapped in with the HTML: a report that fails half-way
    # leaves the older report and its figures as they were
    with atomic_path(out) as html_tmp, atomic_dir(figdir) as tmpdir:
        html = _build(df, study, figdir.name, tmpdir, F, t0, jinja2, pareto_table)
        Path(html_tmp).write_text(html, encoding="utf-8")
    return out


def _load_study_plugins(study: dict) -> None:
    """Load the plug-ins the study ran with (study.json) where they are still here, so that the
    report's showcase and views render their filters too; one that is gone is said so where it
    would have been shown (`aliasing.report.showcase`)."""
    from aliasing.errors import AliasingError
    from aliasing.plugins import load_plugin

    for p in study.get("plugins") or []:
        if not isinstance(p, dict) or p.get("kind") not in ("file", "module"):
            continue
        try:
            load_plugin(p.get("file") if p["kind"] == "file" else p.get("spec"), where="the study's plugins")
        except (AliasingError, TypeError):
            continue


def _read_study(results_dir: Path) -> dict:
    sp = results_dir / "study.json"
    if not sp.is_file():
        raise ReportError(f"{str(sp)!r} is missing: {results_dir} is not a study's results directory")
    try:
        study = json.loads(sp.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ReportError(f"{str(sp)!r} is corrupt ({e}); re-run the study to rewrite it") from None
    ok = isinstance(study, dict) and isinstance(study.get("name"), str) and isinstance(study.get("scene"), dict) and all(
        isinstance(study["scene"].get(k), (int, float)) and not isinstance(study["scene"].get(k), bool) for k in ("fov_y", "plane_size", "repeats"))
    if not ok:
        raise ReportError(f"{str(sp)!r} is not a study as `aliasing study` writes it (name, scene.fov_y, plane_size, repeats); "
                          f"re-run the study to rewrite it")
    return study


_TABLE_COLUMNS = ("filter", "method", "distance", "obliquity", "rotation", "texture_size", "checks", "resolution", "time_shade_s",
                  "storage_ratio")


def missing_metrics(computed) -> list:
    """The `REQUIRED_METRICS` not among ``computed`` (a study's metric names or a results
    table's columns): what a report of it would lack."""
    return [m for m in REQUIRED_METRICS if m not in computed]


def _check_table(df, results_dir) -> None:
    """Refuse a results table a report cannot be drawn from: no rows, only the reference, missing
    columns or metrics, metrics with no finite value."""
    import pandas as pd

    missing = missing_metrics(df.columns)
    if missing:
        raise ReportError(f"the report is built on the metrics {', '.join(REQUIRED_METRICS)}; this study lacks {', '.join(missing)}: "
                          f"add them to the study's [metrics] compute list and run it again")
    cols = [c for c in _TABLE_COLUMNS if c not in df.columns]
    if cols:
        raise ReportError(f"the results table of {results_dir} lacks the column(s) {', '.join(cols)}; re-run the study to rewrite it")
    if not len(df):
        raise ReportError(f"the results table of {results_dir} holds no cells; run the study first")
    if not (df["method"] != "reference").any():
        raise ReportError(f"the results table of {results_dir} holds only the reference; a report compares filters against it: "
                          f"add filters to the study")
    for c in ("distance", "obliquity", "texture_size", "checks", "resolution", "time_shade_s") + REQUIRED_METRICS[2:]:
        vals = pd.to_numeric(df[c], errors="coerce").to_numpy(float)
        if not np.isfinite(vals).any():
            raise ReportError(f"column {c} of the results table of {results_dir} holds no finite number; re-run the study")


def _scenario_text(scenario, df) -> str:
    """The showcase's axes in words: every axis, the ones the study varies first."""
    units = {"obliquity": "°", "rotation": "°"}
    varied = [c for c in scenario if c in df.columns and df[c].nunique() > 1]
    order = varied + [c for c in scenario if c not in varied]

    def val(c):
        v = scenario[c]
        return f"{v:g}{units.get(c, '')}" if isinstance(v, float) else str(v)

    # a fixed texture (an image) has no checker size or check count: its 0 there is not an axis value
    fixed = scenario.get("texture", "checker") != "checker"
    order = [c for c in order if not (fixed and c in ("texture_size", "checks") and not scenario[c])]
    return ", ".join(f"{c.replace('_', ' ')} {val(c)}" for c in order)


def _fmt_cell(k, v) -> str:
    """A number of the means table: NaN (nothing measured) as a dash, never 0; times in ms."""
    if v is None or not np.isfinite(v):
        return "—"
    return f"{v * 1000:.2f} ms" if k == "time_shade_s" else f"{v:.4g}"


def _code_table(study: dict) -> list:
    """The study's code fingerprints (`aliasing.fingerprint`, recorded in study.json), one row per method."""
    rows = []
    for name, fp in sorted((study.get("fingerprints") or {}).items()):
        if isinstance(fp, dict):
            rows.append({"method": name, "digest": fp.get("digest", ""), "own": fp.get("method", ""), "files": len(fp.get("files", {}))})
    return rows


def _build(df, study, fig_name, figdir, F, t0, jinja2, pareto_table) -> str:
    """The report's HTML, its figures written into ``figdir`` (named ``fig_name`` beside the page)."""
    from aliasing.filters import filter_names
    from aliasing.report.findings import closed_form, findings, fmt_error, fmt_ms, regime_label
    from aliasing.report.showcase import AGREE_WITHIN, agreement, render_showcase, strip_rows
    from aliasing.study import analysis as A

    names = [n for n in F.filters_in(df) if n != "reference"]
    methods = dict(zip(df["filter"], df["method"]))
    cand = A.with_scenario_ids(F.first_slice(df[(df["method"] != "reference")], []))
    scenario, showcase_rule, spread = A.showcase_scenario(df)
    # the 3D footprint views render in a child process (aliasing.report.views_job), meanwhile the figures
    from aliasing.report.views_job import start_report_views

    views_job = start_report_views(_showcase_scene_data(study, scenario), figdir)
    F.style()
    figs = {}

    def add(key, fig, caption):
        figs[key] = {"src": _img(F.save(fig, figdir / key)), "caption": caption, "file": f"{fig_name}/{key}.png"}

    add("error_vs_distance", F.error_vs_distance(df), "Aliasing error against viewing distance, one panel per obliquity; where no "
        "pixel is under-sampled the metric is undefined and the panel says so (no point, not a 0).")
    add("heat_aliasing", F.heatmaps(df, "aliasing_error", "viridis"), "Aliasing error over distance x obliquity, per filter (shared "
        "scale); hatched cells are undefined (no under-sampled pixel), not perfect.")
    add("heat_blur", F.heatmaps(df, "blur", "magma_r", vmin=0.0), "Blur over distance x obliquity: the share of the reference's detail "
        "(gradient energy, band by band up to Nyquist) the frame lacks; 0: as sharp as the reference, whatever it aliases; "
        "hatched cells are undefined (nothing in the set to measure).")
    add("aliasing_vs_blur", F.aliasing_vs_blur(df), "Every cell's aliasing error against its blur: a filter trades one for the other, "
        "and the best sit nearest the origin (cells where either is undefined are not drawn).")
    add("accuracy_vs_time", F.accuracy_vs_time(df), "Mean error against mean shading time per viewing regime, and over every scenario "
        f"(right), on log axes (errors below {F.ERROR_FLOOR:g}, an exact method's, drawn at {F.ERROR_FLOOR:g}); the dashed line joins "
        "the Pareto front of the means (labelled), faint points are the single cells.")
    add("storage", F.storage_bars(df), "Storage measured from the arrays, beside 1, 4/3 (MIP) and 4 (RIP).")

    shown = sorted(dict.fromkeys(names), key=lambda n: F.method_rank(methods[n]))  # labels: an option sweep shows each
    show = render_showcase(study, scenario, shown, background=REPORT_BACKGROUND)
    at = df.copy()
    for c, v in scenario.items():
        at = at[at[c] == v]
    errors = {m: float(at[at["filter"] == m]["aliasing_error"].mean()) for m in shown if (at["filter"] == m).any()}
    grid_cols = 2 if len(show.frames) + 1 in (2, 4) else 3  # the reference and the methods in full rows where that is possible
    add("showcase", F.showcase_frames(show, errors, cols=grid_cols), "The showcase frames, cut to the surface, each method's aliasing error in this "
        "scenario from the results table in its title; the orange box is the crop below.")
    add("strip", F.image_strip(show, strip_rows(show), cols=grid_cols), "The crop where the methods differ most, zoomed (pixels kept square), and each "
        "frame minus the reference (luminance, linear light).")
    if show.maps:
        add("maps", F.maps_figure(show.maps, show.box, show.mask), "Per-pixel diagnostics of the showcase: levels of detail, "
            "anisotropy, probe counts; the box is the crop.")
    persp, abl = _extra_frames(show, scenario)
    add("perspective", F.pair_figure(persp, "perspective-correct against affine interpolation (mesh refinement helps)"),
        "Affine (screen-space) interpolation distorts the texture; refining the mesh reduces the depth range per triangle and the distortion.")
    add("ablation", F.pair_figure(abl, "MIP levels averaged in linear light against encoded values (sRGB checker)"),
        "Averaging sRGB-encoded values darkens the far field: a black/white checker should average to 0.5 linear (188 in 8-bit sRGB), not 0.214 (128).")

    views = views_job.result()  # the 3D footprint views of the same scenario
    if "error" not in views:
        views["src"] = _img(Path(views["png"]).read_bytes())
        views["page_b64"] = base64.b64encode(Path(views["html"]).read_bytes()).decode()
        views["file"] = f"{fig_name}/{Path(views['png']).name}"
        views["page"] = f"{fig_name}/{Path(views['html']).name}"
    else:
        import sys

        print(f"report: no 3D footprint views: {views['error']}", file=sys.stderr)

    # summary: per obliquity, the least aliasing error among all, the rest among the methods within the margin
    summary, groups = [], A.group_summary(cand)
    for r in groups:
        summary.append({"obliquity": f"{r['obliquity']:g}°", "regime": A.regime_of(r["obliquity"]), "n": r["n"],
                        "aliasing": _winner_text(r["aliasing"]),
                        "eligible": ", ".join(r["eligible"]) if r["defined"] else "all (aliasing error undefined here)",
                        "blur": _winner_text(r.get("blur")), "rmse": _winner_text(r.get("rmse")),
                        "fast": _winner_text(r["fastest"], fmt_ms)})
    cols = [c for c in ("aliasing_error", "moire", "blur", "blur_magnified", "rmse", "ssim", "flip", "flicker", "mean_lod", "texels_per_pixel", "storage_ratio",
                        "time_shade_s") if c in cand.columns]
    n_scen = cand.groupby(A._scen_cols(cand), dropna=False).ngroups
    counts = {c: A.method_means(cand, c)[1] for c in cols}
    means = {c: A.method_means(cand, c)[0] for c in cols}
    table = [{"filter": n, "cells": [_fmt_cell(c, means[c].get(n)) for c in cols]} for n in names]
    table_cols = [c.replace("_", " ") for c in cols]
    partial = [f"{c.replace('_', ' ')}: {counts[c]} of {n_scen}" for c in cols if counts[c] < n_scen]
    front = pareto_table(df)
    on_front = front[front["on_front"]].groupby("filter").size().reindex(names).fillna(0).astype(int)
    regimes = []
    for rec in A.regime_fronts(cand, ("aliasing_error", "rmse"), include_all=True):
        rows = []
        for e, fr in rec["fronts"].items():
            rows.append({"error": e.replace("_", " "), "front": " → ".join(
                f"{n} ({fmt_error(rec['means'][e][n])}, {fmt_ms(rec['time'][n])})" for n in fr) or "n/a (undefined here)"})
        regimes.append({"label": regime_label(rec) if rec["regime"] != "all scenarios" else f"All scenarios ({rec['n']})", "rows": rows})
    from aliasing import metrics as metrics_mod

    filter_notes = []
    for n in sorted({methods[x] for x in names}, key=F.method_rank):
        if n not in filter_names():  # a peer or frames made elsewhere: no module of ours to quote
            continue
        d = get_descriptor(n)
        parts = _doc_parts(importlib.import_module(d.module))
        # the descriptor's one line and citation where the module's docstring does not say
        parts["summary"] = parts["summary"] or d.summary
        parts["references"] = parts["references"] or ([d.citation] if d.citation else [])
        filter_notes.append({"name": n, **parts})
    ref_mod = importlib.import_module("aliasing.reference")
    env = {k[4:]: v for k, v in df.iloc[0].items() if k.startswith("env_")} if len(df) else {}
    import matplotlib
    import pandas

    env.update(matplotlib=matplotlib.__version__, pandas=pandas.__version__, jinja2=jinja2.__version__)
    f, a = A.ALIAS_MARGIN
    rules = {"regimes": A.regime_rule(), "margin": f"aliasing error is at most {f:g} x the best + {a:g}",
             "ties": f"within {A.TIE_REL:.0%} of the best (or {A.TIE_ABS:g}); times within {A.TIME_TIE_REL:.0%}",
             "showcase": showcase_rule, "win": f"{A.WIN_REL:.0%}"}
    show_info = {"resolution": show.resolution, "scenario": _scenario_text(scenario, df), "study_resolution": scenario.get("resolution"), "box": show.box,
                 "skipped": show.skipped, "spread": spread,
                 "storage": {m: closed_form(methods.get(m, m)) for m in shown}, "agreement": agreement(show), "agree_within": AGREE_WITHIN}
    # interior against edge pixels (aliasing.pixel_sets), where the study measured the edges too
    edge_cols = [c for c in ("aliasing_error", "rmse", "flip") if c in cand.columns and f"{c}_edges" in cand.columns]
    edge_table = [{"filter": n, "cells": [(_fmt_cell(c, A.method_means(cand, c)[0].get(n)), _fmt_cell(c, A.method_means(cand, f"{c}_edges")[0].get(n)))
                                          for c in edge_cols]} for n in names] if edge_cols else []
    loader = jinja2.Environment(loader=jinja2.PackageLoader("aliasing.report", "templates"), autoescape=jinja2.select_autoescape(["html", "html.j2"]))
    html = loader.get_template("report.html.j2").render(
        title=f"aliasing report: {study['name']}", study=study, n_cells=len(df), figs=figs, summary=summary, findings=findings(cand, groups),
        table=table, table_cols=table_cols, partial=partial, n_scenarios=n_scen, on_front=on_front.to_dict(), regimes=regimes,
        rules=rules, show=show_info, edge_cols=[c.replace("_", " ") for c in edge_cols], edge_table=edge_table, metrics_doc=inspect.getdoc(metrics_mod),
        filter_notes=filter_notes, reference_doc=inspect.getdoc(ref_mod), code=_code_table(study), plugins=study.get("plugins", []),
        metric_table=[
            {"name": m.name, "direction": {"lower": "lower", "higher": "higher", "zero": "closer to 0"}[m.direction], "pixels": m.pixels,
             "definition": m.definition} for m in metrics_mod.METRICS.values() if m.name in df.columns], env=env, scenario=scenario, views=views,
        generated=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), build_s=f"{time.perf_counter() - t0:.1f}")
    return html
