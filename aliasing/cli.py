"""The ``aliasing`` command (also ``python -m aliasing``)."""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from aliasing import __version__
from aliasing.errors import AliasingError, suggest
from aliasing.limits import MAX_REFERENCE_SAMPLES

__all__ = ["main"]

OUTPUT_SUFFIXES = (".png", ".exr", ".tif", ".tiff")


def _render(args) -> int:
    from aliasing.raster import INTERPOLATIONS
    from aliasing.render import check_method, render
    from aliasing.scene import load_scene
    from aliasing.texture import write_image

    out = Path(args.output)
    if out.suffix.lower() not in OUTPUT_SUFFIXES:
        raise AliasingError(f"-o/--output must end in one of {', '.join(OUTPUT_SUFFIXES)}, got {str(out)!r}")
    if args.filter is not None:
        check_method(args.filter)
    if args.interp is not None and args.interp not in INTERPOLATIONS:
        raise AliasingError(f"--interp must be one of {', '.join(INTERPOLATIONS)}, got {args.interp!r}{suggest(args.interp, INTERPOLATIONS)}")
    if args.samples is not None and not 1 <= args.samples <= MAX_REFERENCE_SAMPLES:
        raise AliasingError(f"--samples must be in [1, {MAX_REFERENCE_SAMPLES}], got {args.samples}")
    t0 = time.perf_counter()
    scene = load_scene(args.scene)
    check_output(out, "-o/--output")
    t1 = time.perf_counter()
    if args.plan:
        from aliasing.plan import make_plan

        print(make_plan(scene, filter_name=args.filter), file=sys.stderr)
    frame = render(scene, filter_name=args.filter, interpolation=args.interp, reference_samples=args.samples)
    t2 = time.perf_counter()
    write_image(out, frame.image)
    t3 = time.perf_counter()
    cam = scene.camera
    covered = int(frame.mask.sum())
    print(
        f"rendered {args.scene} -> {out}: {cam.width}x{cam.height}, filter {frame.filter}, "
        f"{covered} of {cam.width * cam.height} pixels covered\n"
        f"  load {t1 - t0:.3f} s, raster {frame.timings['raster']:.3f} s, "
        f"shade {frame.timings['shade']:.3f} s, write {t3 - t2:.3f} s",
        file=sys.stderr,
    )
    if frame.filter == "reference":  # the ground truth says how exact it is, per frame
        fallback = int(frame.counters.get("reference_fallback_pixels", 0))
        edges = int(frame.counters.get("reference_edge_pixels", 0))
        print(f"  reference: exact on every pixel ({edges} partly covered)" if not fallback else
              f"  reference: {fallback} pixels by a fallback, largest per-pixel error bound "
              f"{frame.counters.get('reference_error_bound', 0.0):.3g} (the rest exact)", file=sys.stderr)
    return 0


def _plan(args) -> int:
    from aliasing.plan import make_plan, method_options
    from aliasing.render import check_method

    if args.filter is not None:
        check_method(args.filter)
    if args.scene is None:  # `aliasing plan --filter NAME`: the filter's options alone
        if args.filter is None:
            raise AliasingError("plan needs a scene file (the effect plan), or --filter NAME (that filter's options), or both")
        print(method_options(args.filter))
        return 0
    from aliasing.scene import load_scene

    scene = load_scene(args.scene)
    print(make_plan(scene, filter_name=args.filter, diagnostics=args.diagnostics))
    if args.options:
        print()
        print(method_options(args.filter or scene.render.filter))
    return 0


def _study(args) -> int:
    from aliasing.study.analysis import cost_growth, pareto_table
    from aliasing.study.runner import run_study
    from aliasing.study.spec import load_study

    study = load_study(args.study)
    out = Path(args.output or Path("results") / study.name)
    if args.workers is not None and args.workers < 1:
        raise AliasingError(f"--workers must be >= 1, got {args.workers}")
    if args.scheduler is not None and not args.scheduler.startswith(("tcp://", "tls://", "inproc://")):
        raise AliasingError(f"--scheduler must be a Dask scheduler address like tcp://HOST:PORT, got {args.scheduler!r}")
    from aliasing.study.runner import check_study_size

    check_study_size(study, args.yes)
    if args.report:
        if Path(args.report).suffix.lower() != ".html":
            raise AliasingError(f"--report must be an .html file, got {args.report!r}")
        check_output(args.report, "--report")
        from aliasing.report import REQUIRED_METRICS, missing_metrics

        missing = missing_metrics(study.metrics)
        if missing:  # before the sweep: the report would refuse its table only after it
            raise AliasingError(f"--report needs the metrics {', '.join(REQUIRED_METRICS)}; {args.study} lacks {', '.join(missing)}: "
                                f"add them to its [metrics] compute list, or run the study without --report")
    if args.plan:
        from aliasing.study.cells import scenario_scene
        from aliasing.plan import make_plan

        first = next(study.iter_scenarios())
        print(f"plan of the first scenario {first}, per filter it changes only footprints and tables:", file=sys.stderr)
        print(make_plan(scenario_scene(study, first), filter_name=study.filters[0].name, metrics=study.metrics,
                        temporal_frames=study.flicker_frames), file=sys.stderr)
    t0 = time.perf_counter()
    df = run_study(study, out, workers=args.workers, scheduler=args.scheduler, progress=not args.quiet, yes=args.yes)
    print(f"study {study.name}: {len(df)} cells in {time.perf_counter() - t0:.1f} s -> {out}/results.csv, results.parquet", file=sys.stderr)
    if "rmse" in df.columns and (df["method"] != "reference").any():
        front = pareto_table(df)
        if len(front):
            summary = front[front["on_front"]].groupby("filter").size().sort_values(ascending=False)
            print("filters on the Pareto front of RMS error against shading time (scenarios):", file=sys.stderr)
            for name, n in summary.items():
                print(f"  {name:16s} {n}", file=sys.stderr)
    else:
        print("no Pareto front: the study computes no rmse", file=sys.stderr)
    if args.report:
        from aliasing.report import write_report

        write_report(out, args.report)
        print(f"report -> {args.report}", file=sys.stderr)
    for axis in ("resolution", "texture_size"):
        growth = cost_growth(df, axis)
        if growth:
            print(f"cost growth: frame time ~ {axis}^p, fitted p per filter:", file=sys.stderr)
            for name, p in sorted(growth.items(), key=lambda kv: kv[1]):
                print(f"  {name:16s} p = {p:.2f}", file=sys.stderr)
    return 0


def _report(args) -> int:
    from aliasing.report import write_report

    t0 = time.perf_counter()
    out = write_report(args.results, args.output)
    print(f"report -> {out} ({time.perf_counter() - t0:.1f} s)", file=sys.stderr)
    return 0


def _mappings(args) -> int:
    from aliasing.distortion import load_mapping_study, mapping_statistics

    if args.output:
        check_output(args.output, "-o/--output")
    df = mapping_statistics(**load_mapping_study(args.study))
    if args.output:
        from aliasing.study.runner import write_atomic

        write_atomic(Path(args.output), df.to_csv(index=False))
    print(df.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    return 0


def _view(args) -> int:
    from aliasing.pixel_footprints import colour_title
    from aliasing.report.views import FootprintViews
    from aliasing.scene import load_scene

    scene = load_scene(args.scene)
    pixels = []
    for text in args.pixel or []:
        try:
            x, y = (int(v) for v in text.split(","))
        except ValueError:
            raise AliasingError(f"--pixel must be X,Y in whole pixels (e.g. --pixel 256,300), got {text!r}") from None
        pixels.append((x, y))
    try:
        size = tuple(int(v) for v in args.window.lower().split("x"))
        if len(size) != 2 or min(size) < 200 or max(size) > 8192:
            raise ValueError
    except ValueError:
        raise AliasingError(f"--window must be WIDTHxHEIGHT in pixels, each 200..8192 (e.g. 1800x1000), got {args.window!r}") from None
    from aliasing.components import require

    require("views")
    if args.html:
        require("html")  # before any work
    if args.screenshot:
        check_output(args.screenshot, "--screenshot")
    if args.html:
        check_output(args.html, "--html")
    off = bool(args.screenshot or args.html)
    if not off and not os.environ.get("DISPLAY"):
        raise AliasingError("no display for an interactive window: use --screenshot OUT.png or --html OUT.html")
    def report(fp):
        shapes = "; ".join(f"{name}: {shape.caption}" for name, shape in fp.shapes.items())
        print(f"selected pixel {fp.col},{fp.row}: {colour_title('lod')} {fp.lod:.2f}, anisotropy {fp.anisotropy:.2f}; {shapes}",
              file=sys.stderr, flush=True)

    views = FootprintViews(scene, pixels, grid=args.grid, colour_by=args.colour_by, off_screen=off, window_size=size,
                           on_select=None if off else report)
    if args.html:
        print(f"interactive view -> {views.export_html(args.html)}", file=sys.stderr)
    if args.screenshot:
        print(f"views -> {views.screenshot(args.screenshot)}", file=sys.stderr)
    if not off:
        print("click a pixel of the image (top left) to see its footprint, n / b for the next / previous --pixel; "
              "close the window to quit", file=sys.stderr, flush=True)
        views.show()
    views.close()
    return 0


def _check(args) -> int:
    import dataclasses

    from aliasing.study.check import (check_baseline_target, compare, effective_tolerances, format_text, junit_xml, load_tolerances,
                                      pinned_path, pinned_tolerances, results_csv, write_baseline)
    from aliasing.study.runner import load_results

    if args.junit:
        check_output(args.junit, "--junit")
    if args.update_baseline:
        check_baseline_target(args.results, args.baseline)
    results = load_results(args.results)
    fresh = args.update_baseline and not Path(args.baseline).exists()
    if not fresh and not Path(args.baseline).exists():
        raise AliasingError(f"--baseline: no baseline at {args.baseline!r}; take one from these results with "
                            f"`aliasing check {args.results} --baseline {args.baseline} --update-baseline`")
    baseline = None if fresh else load_results(args.baseline)
    pinned = None if fresh else pinned_tolerances(args.baseline)
    tolerances, loosened = effective_tolerances(load_tolerances(args.results), pinned)
    cmp = None
    if fresh:
        print(f"aliasing check: no baseline at {args.baseline} yet: nothing to compare", file=sys.stderr)
    else:
        if pinned is not None:
            print(f"aliasing check: tolerances pinned with the baseline ({pinned_path(args.baseline)})", file=sys.stderr)
        cmp = compare(results, baseline, tolerances)
        cmp = dataclasses.replace(cmp, problems=tuple(cmp.problems) + tuple(loosened))
        print(format_text(cmp, results=str(args.results), baseline=str(args.baseline), strict=args.strict,
                          accepting=args.update_baseline), file=sys.stderr)
        if args.json:
            print(cmp.to_json(args.strict))
        if args.junit:
            from aliasing.atomic import write_atomic

            write_atomic(args.junit, junit_xml(cmp, args.strict))
    if args.update_baseline:
        dst = write_baseline(args.results, args.baseline, results)
        print(f"aliasing check: baseline {dst} written from {results_csv(args.results)} ({len(results)} cells), its tolerances in "
              f"{pinned_path(dst)}; commit both to pin these numbers", file=sys.stderr)
        return 0
    return cmp.exit_code(args.strict)


def _export(args) -> int:
    from aliasing.interchange import empty_objects, export_scene, scene_inputs
    from aliasing.scene import load_scene

    scene = load_scene(args.scene)
    files = export_scene(scene, args.output, inputs=scene_inputs(args.scene))
    for k in empty_objects(scene):
        print(f"aliasing export: note: objects[{k}] has no triangles and is left out (it draws nothing; glTF forbids "
              f"an empty mesh)", file=sys.stderr)
    print(f"exported {args.scene} -> {args.output}: {', '.join(str(Path(f).relative_to(args.output)) for f in files)} "
          f"(conventions in camera.json)", file=sys.stderr)
    return 0


def _score(args) -> int:
    import json
    import math

    from aliasing.errors import OutputError

    from aliasing.interchange import score_frame
    from aliasing.scene import load_scene

    scene = load_scene(args.scene)
    if args.json:
        from aliasing.interchange import same_file, scene_inputs

        for i in [Path(args.frame), *scene_inputs(args.scene)]:
            if same_file(args.json, i):
                raise OutputError(f"--json {args.json!r} is an input of this command ({str(i)!r}); writing it would destroy "
                                  f"that file: choose another --json file")
        check_output(Path(args.json), "--json")
    sc = score_frame(scene, args.frame, check=not args.no_check)
    print(f"scored {args.frame} against the reference of {args.scene}: {sc.alignment.message}", file=sys.stderr)
    for k, v in sc.metrics.items():
        note = f"  (NaN: {sc.notes[k]})" if k in sc.notes else ""
        print(f"{k:16s} {v:.6g}{note}")
    if args.json:
        from aliasing.atomic import write_atomic

        # strict JSON (RFC 8259 has no NaN or Infinity): a metric without a finite value is null, its note says why
        metrics = {k: (v if math.isfinite(v) else None) for k, v in sc.metrics.items()}
        notes = dict(sc.notes)
        for k, v in sc.metrics.items():
            if math.isinf(v) and k not in notes:
                notes[k] = f"{v:+} (JSON has no infinity; e.g. the PSNR of a frame equal to the reference)"
        write_atomic(args.json, json.dumps({"scene": str(args.scene), "frame": str(args.frame), "metrics": metrics, **sc.pixels,
                                            "alignment": sc.alignment.verdict, "notes": notes}, indent=1, allow_nan=False))
    return 0


def _one_line(e: Exception) -> str:
    """The error on one line (a message never spreads over several, whatever it quotes)."""
    return " ".join(str(e).split())


def check_output(path, what):
    from aliasing.atomic import check_output as check

    return check(path, what)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="aliasing", description="Render texture-mapped scenes and measure how texture filters alias and blur.")
    p.add_argument("--version", action="version", version=f"aliasing {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    common = argparse.ArgumentParser(add_help=False)  # options every command takes
    common.add_argument("--plugin", action="append", metavar="FILE_OR_MODULE",
                        help="load a plug-in filter first: a .py file that calls register_filter, or a module name (repeatable)")
    _add = sub.add_parser

    def add_parser(*a, **kw):
        return _add(*a, parents=[common], **kw)

    sub.add_parser = add_parser
    r = sub.add_parser("render", help="render one scene (TOML) to an image", description="Render one scene file to PNG, EXR or TIFF.")
    r.add_argument("scene", help="scene file (TOML), e.g. studies/oblique_plane.toml")
    r.add_argument("-o", "--output", required=True, help="output image: .png (sRGB 8-bit), .exr (linear float), .tif (sRGB 16-bit)")
    r.add_argument("--filter", help="method: a texture filter, 'reference' for the ground truth, or a peer such as gl:trilinear, "
                   "oiio:aniso, mitsuba:spp64 (overrides the scene's render.filter)")
    r.add_argument("--samples", type=int, help="sub-scanlines per pixel for --filter reference (default 8)")
    r.add_argument("--interp", help="uv interpolation: perspective or affine (overrides render.interpolation)")
    r.add_argument("--plan", action="store_true", help="print the effect plan (what is computed and why) first")
    r.set_defaults(func=_render)
    pl = sub.add_parser("plan", help="print which effects a scene needs, why, and their expected cost; or a filter's options",
                        description="Print the effect plan of a scene (what is computed, why, at what cost). With --filter NAME "
                                    "and no scene: list that method's options (shared and its own: type, allowed values, default).")
    pl.add_argument("scene", nargs="?", help="scene file (TOML); leave out with --filter NAME to list the filter's options")
    pl.add_argument("--filter", help="filter to plan for (default: the scene's)")
    pl.add_argument("--options", action="store_true", help="after the plan, list the filter's options too")
    pl.add_argument("--diagnostics", action="store_true", help="plan for per-pixel diagnostics too")
    pl.set_defaults(func=_plan)
    st = sub.add_parser("study", help="run a sweep (TOML) and write its results table", description="Run a study: every scenario x filter, cached and resumable.")
    st.add_argument("study", help="study file, e.g. studies/default.toml")
    st.add_argument("-o", "--output", help="results directory (default results/STUDY_NAME)")
    st.add_argument("--workers", type=int, help="local processes (default: all cores)")
    st.add_argument("--scheduler", help="Dask scheduler address tcp://HOST:PORT to run the cells on a cluster")
    st.add_argument("--report", help="also write the HTML report, e.g. reports/default.html")
    st.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    st.add_argument("--plan", action="store_true", help="print the effect plan of the first scenario first")
    st.add_argument("--yes", action="store_true", help="run a study larger than the cell limit (the estimate is printed first)")
    st.set_defaults(func=_study)
    rp = sub.add_parser("report", help="write the self-contained HTML report of a results directory")
    rp.add_argument("results", help="results directory written by `aliasing study`")
    rp.add_argument("-o", "--output", required=True, help="the .html file to write (figures go beside it)")
    rp.set_defaults(func=_report)
    mp = sub.add_parser("mappings", help="per-mapping Jacobian anisotropy against filter error (cylinder, cube, sphere)")
    mp.add_argument("study", help="mapping study (TOML), e.g. studies/mappings.toml")
    mp.add_argument("-o", "--output", help="also write the table as CSV")
    mp.set_defaults(func=_mappings)
    vw = sub.add_parser("view", help="3D views of pixel footprints (pyvista): on screen, --screenshot or --html")
    vw.add_argument("scene", help="scene file (TOML)")
    vw.add_argument("--pixel", action="append", help="pixel X,Y whose footprint to show (repeatable; the first is selected; "
                    "default: an anisotropic one of the centre column). In the window, click a pixel of the image to select it")
    vw.add_argument("--grid", type=int, default=0, help="also show an N x N spread of footprints across the image in the scene view")
    vw.add_argument("--colour-by", choices=["lod", "anisotropy"], default="lod", help="colour footprints and rays by trilinear LOD "
                    "or log2 anisotropy (default: lod)")
    vw.add_argument("--window", default="1800x1000", help="window or screenshot size WIDTHxHEIGHT (default 1800x1000)")
    vw.add_argument("--screenshot", help="render off screen to this PNG")
    vw.add_argument("--html", help="export an interactive vtk.js page (trame-pyvista) to this .html file")
    vw.set_defaults(func=_view)
    ch = sub.add_parser("check", help="compare results against a baseline; exit 1 when a value moved beyond its tolerance",
                        formatter_class=argparse.RawDescriptionHelpFormatter,
                        description="Compare every metric of every cell of a results table against a baseline (a results\n"
                                    "CSV) within the study's [tolerances], else each metric's registry default.",
                        epilog="exit codes:\n"
                               "  0  every baseline cell compared and held (extra cells in the results are listed, not failed)\n"
                               "  1  a value moved beyond its tolerance, worse OR better (a baseline pins numbers: accept new\n"
                               "     ones deliberately with --update-baseline), a baseline cell is missing from the results,\n"
                               "     or the comparison is incomplete; with --strict, extra cells too\n"
                               "  2  a usage or input error (unreadable table or study.json, bad path)")
    ch.add_argument("results", help="results directory (or results.csv)")
    ch.add_argument("--baseline", required=True, help="baseline results CSV (or results directory)")
    ch.add_argument("--strict", action="store_true", help="fail on cells in the results that the baseline lacks, too")
    ch.add_argument("--json", action="store_true", help="print the whole comparison as JSON (null for NaN) to stdout")
    ch.add_argument("--junit", metavar="FILE", help="write JUnit XML: one testcase per method x metric, failures list the changed cells")
    ch.add_argument("--update-baseline", action="store_true", help="accept the results: print what changed against the old "
                    "baseline (if any), then write the results' results.csv to --baseline FILE; exit 0")
    ch.set_defaults(func=_check)
    ex = sub.add_parser("export", help="write a scene for another renderer: glTF, OBJ, textures (EXR, PNG), camera.json",
                        description="Write the scene's meshes (glTF 2.0 and OBJ with uvs), textures (EXR linear, PNG sRGB) and "
                                    "camera (camera.json, every convention spelled out) into a folder.")
    ex.add_argument("scene", help="scene file (TOML)")
    ex.add_argument("-o", "--output", required=True, help="folder to write into (created)")
    ex.set_defaults(func=_export)
    sc = sub.add_parser("score", help="every metric of a frame made elsewhere against the reference, after an alignment check",
                        description="Score a frame (EXR of linear light; alpha, if any, is coverage) of the scene against the exact "
                                    "reference. It must line up with the scene: a mirrored, flipped, shifted, wrong-sized or "
                                    "sRGB-encoded frame is refused with the likely mismatch named.")
    sc.add_argument("scene", help="scene file (TOML) the frame was rendered from (see `aliasing export`)")
    sc.add_argument("frame", help="the frame: .exr (linear), or .png/.tif (sRGB, decoded)")
    sc.add_argument("--json", help="also write the metrics to this JSON file")
    sc.add_argument("--no-check", action="store_true", help="score even if the alignment check fails (its verdict is still printed)")
    sc.set_defaults(func=_score)
    return p


def main(argv=None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return 2
    try:
        if getattr(args, "plugin", None):
            from aliasing.plugins import load_plugins

            load_plugins(args.plugin, base=Path.cwd(), where="--plugin")
        return args.func(args)
    except AliasingError as e:
        print(f"aliasing {args.command}: error: {_one_line(e)}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader went away (`aliasing plan ... | head`): not an error
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second complaint at exit
        except (OSError, ValueError, AttributeError):
            pass
        return 0
    except OSError as e:  # a file system refusal no check foresaw (disk full, a path removed meanwhile)
        where = f" {e.filename!r}" if getattr(e, "filename", None) else ""
        print(f"aliasing {args.command}: error: cannot use{where}: {e.strerror or e}; check the path and its permissions", file=sys.stderr)
        return 2
    except MemoryError:
        print(f"aliasing {args.command}: error: out of memory; lower the resolution, subdivisions or the study's axes", file=sys.stderr)
        return 2
    except ImportError as e:  # an optional module that `aliasing.components` does not guard
        print(f"aliasing {args.command}: error: a Python module this command needs is missing ({type(e).__name__}: "
              f"{' '.join(str(e).split())}); run `pip install -e .` (the project's dependencies) and try again", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"aliasing {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
