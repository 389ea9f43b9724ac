"""Self-contained HTML comparison reports of a study's results (Jinja2 + matplotlib).

`write_report(results_dir, out_html)` reads ``results.csv`` and ``study.json``, draws every figure
(also saved beside the page as PNG and SVG, in ``<name>_figures/``), renders the frames the image
strips need for one representative scenario, and writes one HTML file with everything embedded
(no network needed to view it).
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


#: The report shows its scenario at this resolution, on the scene files' display grey.
REPORT_RESOLUTION = 256
REPORT_BACKGROUND = (0.18, 0.18, 0.18)


def _scenario_scene_data(study, scenario) -> dict:
    """The report's scenario as a scene mapping (`aliasing.study.cells.scenario_data`, the study's
    one scenario builder): one description for the frames, the maps and the 3D views (which render
    it in a child process, so it must travel as data)."""
    from aliasing.study.cells import scenario_data

    return scenario_data(study["scene"], scenario, resolution=REPORT_RESOLUTION, background=REPORT_BACKGROUND)


def _scenario_frames(study, scenario, names):
    """Frames, reference and diagnostics of one scenario for the strips and maps, every one made
    by `aliasing.render.render` from one rasterization."""
    import dataclasses

    from aliasing.filters import FilterOptions
    from aliasing.geometry import checker_plane
    from aliasing.plan import Plan, make_plan
    from aliasing.render import render
    from aliasing.scene import parse_scene
    from aliasing.texture import checkerboard

    scene = parse_scene(_scenario_scene_data(study, scenario), source="<report scenario>")
    cam = scene.camera
    # one rasterization with what every method shown needs (the Jacobian for the footprint filters)
    plan = Plan.union([make_plan(scene, filter_name=n, diagnostics=True) for n in list(names) + [DEFAULT_MIP]])
    first = render(scene, filter_name="reference", plan=plan)
    frags, ref = first.fragments, first.image
    frames, maps = {}, {}
    for n in names:
        frame = render(scene, filter_name=n, options=FilterOptions(), fragments=frags, diagnostics=True)
        frames[n] = frame.image
        # every per-pixel map the filter's descriptor declares
        for key, title, cmap in get_descriptor(n).maps:
            img = np.full(frags.shape, np.nan)
            v = np.asarray(frame.diagnostics[key], float)
            img[frags.mask] = np.log2(np.clip(v, 1, 1e6)) if "log2" in title else v
            maps[title] = (img, cmap)
    # perspective against affine interpolation, coarse and refined meshes
    persp = {}
    for label, interp, sub in (("perspective, 2 triangles", "perspective", 1), ("affine, 2 triangles", "affine", 1),
                               ("affine, 8x8 quads", "affine", 8), ("affine, 32x32 quads", "affine", 32)):
        # a plane wholly in front of the eye (depth 1.3 to 10.7: ratio 8), so no near-plane cut
        m2 = checker_plane(cam, size=10.0, repeats=5.0, distance=6.0, obliquity=70.0, rotation=0.0, subdivisions=sub)
        plane = dataclasses.replace(scene, objects=[dataclasses.replace(scene.objects[0], mesh=m2)])
        persp[label] = render(plane, filter_name=DEFAULT_MIP, interpolation=interp, options=FilterOptions()).image
    # linear-light against encoded-space MIP averaging, on an sRGB black/white checker
    srgb = dataclasses.replace(scene, textures={"checker": checkerboard(int(scenario["texture_size"]), int(scenario["checks"]),
                                                                        encoding="srgb")})
    abl = {}
    far = frags.mask.copy()
    rows = np.nonzero(frags.mask.any(axis=1))[0]
    far[rows[min(len(rows) - 1, 12)]:] = False
    for label, lin in (("averaged in linear light", True), ("averaged in sRGB-encoded values", False)):
        img = render(srgb, filter_name=DEFAULT_MIP, options=FilterOptions(linear_light=lin), fragments=frags).image
        abl[f"{label}\nfar rows: {img[far][:, 0].mean():.3f} linear"] = img
    return frames, ref, frags.mask, maps, persp, abl


def _idxmin(series) -> str:
    """The label of the smallest value, or "n/a" where nothing was measured (all NaN)."""
    series = series.dropna()
    return str(series.idxmin()) if len(series) else "n/a (nothing to measure)"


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


def _check_table(df, results_dir) -> None:
    """Refuse a results table a report cannot be drawn from: no rows, only the reference, missing
    columns or metrics, metrics with no finite value."""
    import pandas as pd

    missing = [m for m in REQUIRED_METRICS if m not in df.columns]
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


def _build(df, study, fig_name, figdir, F, t0, jinja2, pareto_table) -> str:
    """The report's HTML, its figures written into ``figdir`` (named ``fig_name`` beside the page)."""
    names = [n for n in F.filters_in(df) if n != "reference"]
    methods = dict(zip(df["filter"], df["method"]))
    scen_cols = ["distance", "obliquity", "rotation", "texture_size", "checks", "resolution"]
    cand = F.first_slice(df[(df["method"] != "reference")], [])
    worst = cand.groupby(scen_cols)["aliasing_error"].max().dropna().sort_values()
    scenario = dict(zip(scen_cols, worst.index[-1] if len(worst) else cand.iloc[0][scen_cols]))
    # the 3D footprint views render in a child process (aliasing.report.views_job), meanwhile the figures
    from aliasing.report.views_job import start_report_views

    views_job = start_report_views(_scenario_scene_data(study, scenario), figdir)
    F.style()
    figs = {}

    def add(key, fig, caption):
        figs[key] = {"src": _img(F.save(fig, figdir / key)), "caption": caption, "file": f"{fig_name}/{key}.png"}

    add("error_vs_distance", F.error_vs_distance(df), "Aliasing error against viewing distance, one panel per obliquity.")
    add("heat_aliasing", F.heatmaps(df, "aliasing_error", "viridis"), "Aliasing error over distance x obliquity, per filter (shared scale).")
    add("heat_blur", F.heatmaps(df, "blur", "PuOr_r", centred=True), "Blur over distance x obliquity (0: as sharp as the reference; below 0: extra, aliased detail).")
    add("aliasing_vs_blur", F.aliasing_vs_blur(df), "Every cell's aliasing error against its blur: a filter trades one for the other.")
    add("accuracy_vs_time", F.accuracy_vs_time(df), "RMS error against shading time; the dashed line joins the filters on the Pareto front of the means.")
    add("storage", F.storage_bars(df), "Storage measured from the arrays, beside 1, 4/3 (MIP) and 4 (RIP).")

    frames, ref, mask, maps, persp, abl = _scenario_frames(study, scenario, sorted({methods[n] for n in names}, key=F.method_rank))
    rows = np.nonzero(mask.any(axis=1))[0]
    r0 = int(rows[0]) if len(rows) else 0
    crop = ((r0, min(256, r0 + 96)), (80, 176))
    add("strip", F.image_strip(frames, ref, crop), f"The same crop across filters and the reference, and each frame minus the reference (scenario {scenario}).")
    if maps:
        add("maps", F.maps_figure(maps), "Per-pixel diagnostics of the same scenario: levels of detail, anisotropy, probe counts.")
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

    # summary: per obliquity, the best filter by aliasing error, by blur and the fastest adequate one
    summary = []
    for o, g in cand.groupby("obliquity"):
        m = g.groupby("filter")[["aliasing_error", "blur", "rmse", "time_shade_s"]].mean()
        ok = m[m["rmse"] <= m["rmse"].min() * 1.5]
        summary.append({"obliquity": f"{o:g}°", "aliasing": _idxmin(m["aliasing_error"]), "blur": _idxmin(m["blur"].abs()),
                        "rmse": _idxmin(m["rmse"]), "fast": _idxmin(ok["time_shade_s"])})
    table = (cand.groupby("filter")[[c for c in ("aliasing_error", "moire", "blur", "rmse", "ssim", "flicker", "mean_lod", "texels_per_pixel",
                                                    "storage_ratio", "time_shade_s") if c in cand.columns]].mean().reindex(names))
    front = pareto_table(df)
    on_front = front[front["on_front"]].groupby("filter").size().reindex(names).fillna(0).astype(int)
    from aliasing import metrics as metrics_mod

    filter_notes = []
    for n in sorted({methods[x] for x in names}, key=F.method_rank):
        mod = importlib.import_module(get_descriptor(n).module)
        filter_notes.append({"name": n, **_doc_parts(mod)})
    ref_mod = importlib.import_module("aliasing.reference")
    env = {k[4:]: v for k, v in df.iloc[0].items() if k.startswith("env_")} if len(df) else {}
    import matplotlib
    import pandas

    env.update(matplotlib=matplotlib.__version__, pandas=pandas.__version__, jinja2=jinja2.__version__)
    loader = jinja2.Environment(loader=jinja2.PackageLoader("aliasing.report", "templates"), autoescape=jinja2.select_autoescape(["html", "html.j2"]))
    html = loader.get_template("report.html.j2").render(
        title=f"aliasing report: {study['name']}", study=study, n_cells=len(df), figs=figs, summary=summary,
        table=table.reset_index().to_dict("records"), on_front=on_front.to_dict(), metrics_doc=inspect.getdoc(metrics_mod),
        filter_notes=filter_notes, reference_doc=inspect.getdoc(ref_mod), metric_table=[
            {"name": m.name, "direction": {"lower": "lower", "higher": "higher", "zero": "closer to 0"}[m.direction], "pixels": m.pixels,
             "definition": m.definition} for m in metrics_mod.METRICS.values() if m.name in df.columns], env=env, scenario=scenario, views=views,
        generated=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), build_s=f"{time.perf_counter() - t0:.1f}")
    return html
