"""One scenario of a study: build the scene, render the reference once, then every filter, and
measure. Each (scenario, filter) pair is a cell: one row of the results table."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import platform
import time

import numpy as np

from aliasing import __version__
from aliasing.metrics import measure
from aliasing.raster import FrameBuffers, rasterize
from aliasing.filters import DEFAULT_FILTER
from aliasing.methods import describe
from aliasing.jit import compile_log
from aliasing.render import render

__all__ = ["cell_key", "run_scenario", "scenario_scene", "scenario_fragments", "method_frame", "environment", "with_fingerprints",
           "fingerprint_of"]


def environment() -> dict:
    """The row's ``env_*`` columns: this package, Python, the machine and the libraries that move
    numbers (`aliasing.fingerprint.LIBRARIES`)."""
    from aliasing.sources import library_versions

    return {"aliasing": __version__, **library_versions(), "machine": platform.machine()}


def _texture_identity(study, scenario: dict):
    """What a scenario's texture is made of: nothing beyond the axes for the checker, else its
    table and the SHA-256 of the file it reads."""
    from aliasing.study.spec import CHECKER, texture_table

    name = scenario.get("texture", CHECKER)
    if name == CHECKER:
        return None
    return {"table": texture_table(study, name), "sha256": study.texture_digests.get(name)}


def with_fingerprints(study):
    """``study`` with the `aliasing.fingerprint.Fingerprint` of each of its methods made now (so
    that every key of one run names the code as it was when the run started)."""
    from aliasing.fingerprint import method_fingerprint

    prints = {f.name: method_fingerprint(f.name) for f in study.filters}
    prints.setdefault("reference", method_fingerprint("reference"))
    return dataclasses.replace(study, fingerprints=prints)


def fingerprint_of(study, name: str):
    """The `Fingerprint` of method ``name`` in ``study`` (made now if the study has none yet)."""
    fp = study.fingerprints.get(name)
    if fp is None:
        from aliasing.fingerprint import method_fingerprint

        fp = method_fingerprint(name)
    return fp


def cell_key(study, scenario: dict, fspec) -> str:
    """Content hash of everything a cell's result depends on: the study's settings, the scenario,
    the method and its options, and the fingerprint of the code that computes it (the method's
    own, the shared frame path, the reference and metrics, the libraries' versions)."""
    blob = json.dumps({"aliasing": __version__, "code": fingerprint_of(study, fspec.name).digest,
                       "reference": fingerprint_of(study, "reference").digest, "scene": study.scene, "scenario": scenario,
                       "filter": fspec.name, "options": str(fspec.options), "metrics": list(study.metrics),
                       "flicker_frames": study.flicker_frames if "flicker" in study.metrics else 0,
                       "repeats": study.repeats, "pixel_sets": list(study.pixel_sets),
                       "texture": _texture_identity(study, scenario)}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:20]


def _shifted(cam, shift, distance):
    """The scenario's camera under sub-pixel motion: the eye moved in its image plane so that the
    plane centre (at ``distance``) moves by ``shift`` pixels."""
    if shift == (0.0, 0.0):
        return cam
    k = distance / cam.focal_px
    pos = np.asarray(cam.position) + k * (shift[0] * cam.right + shift[1] * cam.true_up)
    return dataclasses.replace(cam, position=tuple(pos), target=tuple(np.asarray(cam.target) + pos))


def _storage(fname, tex, options) -> int:
    if fname == "reference":
        return tex.nbytes
    return describe(fname).storage_bytes(tex, options)


def _frame(scene, fspec, frags, diagnostics: bool = False):
    """A method's `Frame` of a scenario's scene from the scenario's fragments (`render`)."""
    name = "reference" if fspec is None else fspec.name
    return render(scene, filter_name=name, options=None if fspec is None else fspec.options, fragments=frags, diagnostics=diagnostics)


def scenario_data(scene: dict, scenario: dict, *, resolution: int | None = None, background=(0.0, 0.0, 0.0),
                  textures: dict | None = None) -> dict:
    """One scenario as a scene mapping (the parsed-TOML form `aliasing.scene.parse_scene` reads):
    the study's camera (``[scene]`` of the study file: fov_y, plane_size, repeats), the scenario's
    texture (``scenario["texture"]``: the checker of its texture_size and checks, else the fixed
    texture of that name: a table of ``textures``, the study's ``[textures.NAME]``, or a bundled
    scikit-image photograph) and the plane at the scenario's distance, obliquity and rotation. The
    one scenario builder: studies render it at the scenario's resolution on black, the report at its
    own resolution on the display grey (and hands the mapping to its views' child process)."""
    from aliasing.study.spec import CHECKER

    res = int(resolution or scenario["resolution"])
    tname = scenario.get("texture", CHECKER)
    if tname == CHECKER:
        table = {"kind": "checker", "size": int(scenario["texture_size"]), "checks": int(scenario["checks"])}
    else:
        table = dict((textures or {}).get(tname, {"kind": "skimage", "image": tname}))
    return {"camera": {"position": [0.0, 0.0, 0.0], "target": [0.0, 0.0, 1.0], "up": [0.0, 1.0, 0.0], "fov_y": float(scene["fov_y"]),
                       "resolution": [res, res], "near": 0.01, "far": 1000.0},
            "textures": {tname: table},
            "objects": [{"type": "checker_plane", "texture": tname, "size": float(scene["plane_size"]), "repeats": float(scene["repeats"]),
                         "distance": float(scenario["distance"]), "obliquity": float(scenario["obliquity"]),
                         "rotation": float(scenario.get("rotation", 0.0)), "subdivisions": int(scenario.get("subdivisions", 1))}],
            "render": {"filter": DEFAULT_FILTER, "interpolation": scenario.get("interpolation", "perspective"), "background": list(background)}}


def scenario_scene(study, scenario: dict, **kw):
    """The `Scene` of one scenario (`scenario_data`, parsed)."""
    from aliasing.scene import parse_scene

    return parse_scene(scenario_data(study.scene, scenario, textures=study.textures, **kw), source="<study scenario>")


def scenario_fragments(study, scenario: dict, *, full: bool = False):
    """(scene, fragments, plan) of one scenario: the scene, its plan and the fragments every
    method of the scenario shades (with the Jacobian: the masks and footprint filters need it)."""
    from aliasing.plan import Plan, make_plan

    scene = scenario_scene(study, scenario)
    # one rasterization serves every method of the scenario: the union of their plans, with the
    # Jacobian on (the under-sampled and resolvable masks of the metrics read it)
    plans = [make_plan(scene, filter_name=f.name, diagnostics=True, metrics=study.metrics, temporal_frames=study.flicker_frames)
             for f in study.filters] or [make_plan(scene, filter_name="reference", diagnostics=True, metrics=study.metrics)]
    plan = Plan.full() if full else Plan.union(plans)
    frags = rasterize([scene.objects[0].mesh], scene.camera, **_raster_kw(plan, scenario))
    return scene, frags, plan


def _raster_kw(plan, scenario) -> dict:
    return dict(perspective_auto=not plan.forced, depth_test=plan.on("z_buffer"), extras=plan.forced,
                interpolation=scenario.get("interpolation", "perspective"))


def method_frame(scene, fspec, frags, *, name: str | None = None, diagnostics=None):
    """One method's image of a scenario's scene (``fspec`` None or ``name="reference"``: the reference)."""
    if fspec is None and name not in (None, "reference"):
        from aliasing.study.spec import FilterSpec

        fspec = FilterSpec(name)
    return _frame(scene, fspec, frags, bool(diagnostics)).image


def _timed_once(fn):
    """(result, seconds) of one call, timed again if numba compiled anything during it: a
    recorded time never includes compilation."""
    log = compile_log()
    n = len(log.compiled)
    t0 = time.perf_counter()
    out = fn()
    dt = time.perf_counter() - t0
    if len(log.compiled) != n:
        t0 = time.perf_counter()
        fn()
        dt = time.perf_counter() - t0
    return out, dt


def _timed_reference(scene, frags, repeats: int):
    """(the reference `Frame`, its shading time): the best of ``repeats`` frames after the first,
    as the filters' times are (a one-shot time on a loaded machine was up to 5x a warm one); the
    first (`_timed_once`) takes any compilation, so a recorded time never includes it."""
    frame, _ = _timed_once(lambda: _frame(scene, None, frags))
    best = min(_frame(scene, None, frags).timings["shade"] for _ in range(max(1, repeats)))
    return frame, best


def run_scenario(study, scenario: dict, filters: list, *, frames_dir=None, full: bool = False) -> list[dict]:
    """Rows (one per filter spec in ``filters``) for one scenario of ``study``.

    The scenario follows the effect plan (`aliasing.plan`): a single plane needs no z-buffer,
    constant-depth triangles no perspective correction, point and bilinear no Jacobian for
    shading, and shifted frames are rendered only for the flicker metric. ``full=True`` forces
    every effect on (the benchmark's baseline). The caller warms the process first
    (`aliasing.study.warmup.ensure_warm`), so that no recorded time includes loading a kernel;
    a compilation during the reference's timing is caught and not counted.
    """
    scene, frags, plan = scenario_fragments(study, scenario, full=full)
    cam, mesh = scene.camera, scene.objects[0].mesh
    tex = scene.textures[scene.objects[0].texture]
    raster_kw = _raster_kw(plan, scenario)
    meshes = [mesh]
    interp = raster_kw["interpolation"]
    uv_error = 0.0
    if interp != "perspective" and "uv_error" in study.metrics:
        # texel-space error of the interpolated uv against the exact (perspective-correct) values
        exact = rasterize(meshes, cam, jacobian=False, extras=False)
        both = frags.mask & exact.mask
        d = (frags.uv[both] - exact.uv[both]) * np.array([tex.width, tex.height])
        uv_error = float(np.sqrt(np.mean(np.sum(d * d, axis=1)))) if both.any() else 0.0
    t_raster = np.inf
    reused = FrameBuffers()  # these frames are only timed: into memory kept between them, as a renderer does
    for _ in range(study.repeats + 1):  # best of repeats, like the shading stage (the first touches the memory)
        t0 = time.perf_counter()
        rasterize(meshes, cam, buffers=reused, **raster_kw)
        t_raster = min(t_raster, time.perf_counter() - t0)
    ref_frame, t_ref = _timed_reference(scene, frags, study.repeats)
    ref = ref_frame.image
    ref_counters = [ref_frame.counters]
    # flicker: frames under sub-pixel motion, and the reference's
    shifts = [(0.0, 0.0)] + [((k * 0.37) % 1.0, (k * 0.61) % 1.0) for k in range(1, study.flicker_frames)]
    moving = None
    if plan.on("temporal"):
        moving = []
        for s in shifts:  # the same plane seen from the moving eye
            if s == (0.0, 0.0):  # the unmoved eye: the scenario's own fragments and reference
                moving.append((scene, frags, ref))
                continue
            moved = dataclasses.replace(scene, camera=_shifted(cam, s, scenario["distance"]))
            f2 = rasterize(meshes, moved.camera, **raster_kw)  # (the same interpolation as the frame)
            mref = _frame(moved, None, f2)
            ref_counters.append(mref.counters)
            moving.append((moved, f2, mref.image))
    rows = []
    for fspec in filters:
        if fspec.name == "reference":  # the scenario's reference, made and timed once above
            image, diag, best = ref, {}, t_ref
        else:
            frame = _frame(scene, fspec, frags, diagnostics=True)
            image, diag = frame.image, frame.diagnostics
            best = np.inf
            for _ in range(study.repeats):  # best of repeats of the shading stage, warm
                best = min(best, _frame(scene, fspec, frags).timings["shade"])
        row = dict(scenario)
        row.update(filter=fspec.key, method=fspec.name, options=str(fspec.options), temporal_frames=len(moving) if moving else 0,
                   encoding=tex.encoding, texture_width=tex.width, texture_height=tex.height)

        def motion(fspec=fspec, image=image):
            refs, ids = [mv[2] for mv in moving], [mv[1].object_id for mv in moving]
            if fspec.name == "reference":  # its moving frames are the references already made
                return refs, refs, ids
            # the unmoved eye's frame is the one just rendered
            return [image if mv[1] is frags else _frame(mv[0], fspec, mv[1]).image for mv in moving], refs, ids

        # the metrics over each pixel set (aliasing.metrics.measure: the registry and the one set rule),
        # with the pattern's cells (checks or texels) for the under-sampled and resolvable pixels
        row.update(measure(study.metrics, image, ref, frags, tex.cell_counts, pixel_sets=study.pixel_sets,
                           moving=motion if moving is not None else None, uv_error=uv_error))
        lod = diag.get("lod", diag.get("lod_u"))
        row["mean_lod"] = float(np.mean(lod)) if lod is not None and len(lod) else float("nan")  # no level of detail: not 0
        tx = diag.get("texels")
        fixed = None if fspec.name == "reference" else describe(fspec.name).texels
        row["texels_per_pixel"] = float(np.mean(tx)) if tx is not None and len(tx) else (fixed if fixed is not None else float("nan"))
        row["storage_bytes"] = _storage(fspec.name, tex, fspec.options)
        row["storage_ratio"] = row["storage_bytes"] / tex.nbytes
        row["time_raster_s"] = t_raster
        row["time_shade_s"] = best
        row["time_reference_s"] = t_ref
        # the ground truth's own exactness over the scenario's reference frames (the moving ones
        # included): pixels integrated otherwise, and the largest per-pixel error bound (0: exact)
        row["reference_fallback_px"] = sum(int(rc.get("reference_fallback_pixels", 0)) for rc in ref_counters)
        row["reference_error_bound"] = max(float(rc.get("reference_error_bound", 0.0)) for rc in ref_counters)
        row["reference_edge_px"] = int(ref_frame.counters.get("reference_edge_pixels", 0))
        row["time_frame_s"] = t_raster + best
        row["fingerprint"] = fingerprint_of(study, fspec.name).digest
        row.update({f"env_{k}": v for k, v in environment().items()})
        if frames_dir is not None:
            from aliasing.texture import write_image

            write_image(frames_dir / f"{cell_key(study, scenario, fspec)}.png", image)
        rows.append(row)
    return rows
