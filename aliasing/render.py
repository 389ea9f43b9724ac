"""Rendering a scene: rasterize, then shade every covered pixel through the chosen filter, or hand
the scene to a peer (`aliasing.methods`); every method's frame is made here."""

from __future__ import annotations

import time
from collections.abc import Mapping

import numpy as np

from aliasing.errors import FilterError
from aliasing.filters import PLAIN_FILTER, FilterOptions, get_descriptor
from aliasing.filters.registry import origin
from aliasing.limits import MAX_COLOUR
from aliasing.footprint import global_triangles
from aliasing.frame import Frame
from aliasing.methods import check_method, check_options, method_names, parse_method, parse_options, require_method
from aliasing.raster import Fragments, FrameBuffers, rasterize
from aliasing.raster.derivatives import quad_jacobian
from aliasing.raster.fragments import allocator, fill_and_index, fill_uncovered, gather_rows, scatter_rows
from aliasing.raster.projective import object_offsets, projective_maps

__all__ = ["Frame", "render", "shade", "method_names", "check_method", "own_bilinear", "check_peer_frame", "check_fragments",
           "bracket_frames", "scene_contrast"]

#: The colour counts a filter's ``sample`` may return besides its texture's own (grey, RGB, RGBA):
#: `aliasing.raster.fragments.scatter_rows` repeats grey into RGB and drops alpha.
COLOUR_CHANNELS = (1, 3, 4)


def _plugin(desc) -> str:
    return f"filter {desc.name!r} (from {desc.module or 'an unnamed module'})"


def _call_plugin(desc, what: str, fn, *args, **kw):
    """``fn(*args, **kw)``, a plug-in's exception as one FilterError naming the filter and module
    (a traceback from inside a user's module names neither, nor what the renderer was doing)."""
    try:
        return fn(*args, **kw)
    except MemoryError:
        raise
    except Exception as e:
        raise FilterError(f"{_plugin(desc)} raised {type(e).__name__} in its {what}: {' '.join(str(e).split()) or '(no message)'}") from e


def _check_colours(desc, colours, n: int, channels: int) -> np.ndarray:
    """A plug-in's ``sample`` output, checked before the scatter reads it: an np.ndarray (n, C),
    C in `COLOUR_CHANNELS` or the texture's ``channels``, float32 or float64, every value finite
    and within +-`MAX_COLOUR` (checked in float64: 1e39 would be inf once a frame is float32).
    The scatter has no bounds check (N-1 rows read a pixel past the array), numba's typing errors
    name neither the filter nor the contract, and NaN would end as NaN metrics with no note."""
    want = f"return an np.ndarray of shape ({n}, C) (one row per pixel, C in 1, 3, 4), dtype float32 or float64"
    if not isinstance(colours, np.ndarray):
        raise FilterError(f"{_plugin(desc)}: sample returned {type(colours).__name__}, not an array; {want}")
    if colours.dtype not in (np.float32, np.float64):
        raise FilterError(f"{_plugin(desc)}: sample returned dtype {colours.dtype}; {want} (convert with .astype(np.float64))")
    if colours.ndim != 2 or colours.shape[0] != n or colours.shape[1] not in COLOUR_CHANNELS + (channels,):
        raise FilterError(f"{_plugin(desc)}: sample returned shape {colours.shape} for {n} pixels; {want}")
    _check_values(desc, "sample returned", colours)
    return colours


def _check_values(desc, what: str, values) -> None:
    if not values.size:
        return
    hi, lo = float(values.max()), float(values.min())
    if not (hi == hi and lo == lo) or max(hi, -lo) > MAX_COLOUR:  # NaN fails both comparisons
        bad = ~(np.abs(values.astype(np.float64)) <= MAX_COLOUR)
        rows = int(bad.reshape(len(values), -1).any(axis=1).sum())
        raise FilterError(f"{_plugin(desc)}: {what} NaN, inf or values beyond +-{MAX_COLOUR:g} at {rows} of {len(values)} pixels; "
                          f"return finite linear-light colours")


def _check_diagnostics(desc, diagnostics, n: int) -> None:
    """Every diagnostic a plug-in declares, filled with one value per pixel (the study, the report's
    maps and the views read them by key)."""
    for key in desc.diagnostics:
        if key not in diagnostics:
            raise FilterError(f"{_plugin(desc)} declares the diagnostic {key!r} but did not fill it; set diagnostics[{key!r}] "
                              f"to one value per pixel ({n}) in its sample, or drop it from the descriptor's diagnostics")
        if np.shape(diagnostics[key]) != (n,):
            raise FilterError(f"{_plugin(desc)}: diagnostics[{key!r}] has shape {np.shape(diagnostics[key])} for {n} pixels; "
                              f"fill it with one value per pixel, shape ({n},)")


def shade(fragments: Fragments, textures: list, filter_name: str, options, background, *, meshes=None, camera=None,
          diagnostics=None, buffers: FrameBuffers | None = None) -> np.ndarray:
    """Colour each covered pixel by sampling its object's texture with the named filter.

    ``textures[k]`` is the `Texture` of object k; uncovered pixels get ``background`` (linear RGB).
    The Jacobian handed to the filter is in texels of the base level per pixel: the exact one, or
    with ``options.derivatives == "quad"`` GPU-style 2 x 2 quad differences (which need the
    ``meshes`` and ``camera`` to evaluate helper pixels). ``diagnostics``, if a dict, receives the
    footprint filter's per-pixel diagnostics in covered-pixel order (one object's; the last one's
    when there are several). ``buffers``: write the image into this reused memory
    (`aliasing.raster.FrameBuffers`; the next frame made with it overwrites it).

    A plug-in filter (`aliasing.filters.registry.origin` not "builtin") is checked where its
    output enters the frame: its exceptions become one FilterError naming it, its colours must be
    (N, C) float arrays of finite values, its declared diagnostics filled (`_check_colours`,
    `_check_diagnostics`); the built-in filters are trusted (no per-frame cost).
    """
    desc = get_descriptor(filter_name)
    plugin = origin(desc.name) != "builtin"
    options = (options or FilterOptions()).for_filter(desc)  # its own options' defaults where unset
    h, w = fragments.shape
    get = allocator(buffers)
    image = get("image", (h, w, 3))
    several = len(textures) > 1
    ids = fragments.object_id if several else None  # (made on first use: one texture needs no ids)
    if several:
        fill_uncovered(image, fragments.mask, background)  # every covered pixel is shaded below
        if fragments.mask.any() and int(ids.max()) >= len(textures):
            raise ValueError(f"shade() needs one texture per object: got {len(textures)} textures for {int(ids.max()) + 1} objects")
    else:  # one texture: the background and the covered pixels' indices in one pass
        covered = fill_and_index(image, fragments.mask, background, get("pixel_indices", (h * w,), np.int64))
    for k, tex in enumerate(textures):
        idx = fragments.pixel_indices(ids == k) if several else covered
        if not len(idx):
            continue
        # the filter's fused pass where it has one and it applies; else gather -> sample -> scatter
        if desc.shade is not None:
            if not plugin:
                if desc.shade(tex, fragments, idx, image, options, diagnostics):
                    continue
            elif _call_plugin(desc, "shade pass", desc.shade, tex, fragments, idx, image, options, diagnostics):
                _check_values(desc, "its shade pass wrote", image.reshape(-1, image.shape[2])[idx])
                if diagnostics is not None:
                    _check_diagnostics(desc, diagnostics, len(idx))
                continue
        if not desc.footprint:  # it declares it reads no footprint: the renderer computes none for it
            jac = None
        elif options.derivatives == "quad":
            if meshes is None or camera is None:
                raise ValueError("derivatives='quad' needs the meshes and camera: pass meshes= and camera= to shade()")
            maps = projective_maps(meshes, camera)
            gtri = global_triangles(fragments.mask, fragments.object_id, fragments.triangle_id, object_offsets(meshes))
            jac = quad_jacobian(maps, gtri, idx, tex.width, tex.height)
        else:
            jac = fragments.texel_jacobian(tex.width, tex.height, indices=idx)
        kw = {} if diagnostics is None else {"diagnostics": diagnostics}
        if not plugin:
            colours = desc.sample(tex, gather_rows(fragments.uv, idx), jac, options=options, **kw)
        else:
            colours = _call_plugin(desc, "sample", desc.sample, tex, gather_rows(fragments.uv, idx), jac, options=options, **kw)
            colours = _check_colours(desc, colours, len(idx), tex.channels)
            if diagnostics is not None:
                _check_diagnostics(desc, diagnostics, len(idx))
        scatter_rows(image, idx, colours)  # grey repeats into RGB, alpha is dropped
    return image


def own_bilinear(scene, fragments: Fragments, *, flip_u: bool = False, flip_v: bool = False) -> np.ndarray:
    """Our bilinear image of ``scene`` from ``fragments``, optionally with u or v reversed
    (u -> 1 - u, v -> 1 - v: the texture mirrored about its centre, texel centres onto texel
    centres): what `aliasing.alignment` compares a frame made elsewhere with."""
    frags = fragments
    if flip_u or flip_v:
        import dataclasses

        uv = fragments.uv.copy()
        for k, flip in ((0, flip_u), (1, flip_v)):
            if flip:
                uv[..., k][fragments.mask] = 1.0 - uv[..., k][fragments.mask]
        frags = dataclasses.replace(fragments, uv=uv, jacobian_terms=None)  # (bilinear reads no Jacobian; the terms belong to the unflipped uv)
    return shade(frags, [scene.textures[o.texture] for o in scene.objects], PLAIN_FILTER, FilterOptions(), scene.render.background)


def bracket_frames(scene, fragments: Fragments) -> dict:
    """Our two frames of ``scene`` that bracket what any renderer makes of it (`aliasing.alignment`'s
    ceiling): point sampling (no prefilter) and trilinear one level coarser (``lod_bias = +1``: a
    box twice the footprint's major axis, blurrier than any default level choice). The second
    needs the Jacobian: fragments rasterized without it are rasterized again for it."""
    textures = [scene.textures[o.texture] for o in scene.objects]
    bg = scene.render.background
    from aliasing.filters import DEFAULT_MIP, UNFILTERED

    out = {UNFILTERED: shade(fragments, textures, UNFILTERED, FilterOptions(), bg)}
    blur = FilterOptions(lod_bias=1.0)
    if fragments.jacobian_terms is not None:
        out[f"{DEFAULT_MIP}, lod_bias +1"] = shade(fragments, textures, DEFAULT_MIP, blur, bg)
    else:
        out[f"{DEFAULT_MIP}, lod_bias +1"] = render(scene, filter_name=DEFAULT_MIP, options=blur).image
    return out


def scene_contrast(scene) -> float:
    """The largest range of linear-light texel values over a channel of the scene's textures
    (border colours included where they show: `Texture.texel_range`)."""
    ranges = [np.max(hi - lo) for lo, hi in (scene.textures[o.texture].texel_range() for o in scene.objects)]
    return float(max(ranges, default=0.0))


def check_peer_frame(scene, fragments: Fragments, image, coverage, what: str, *, check: bool = True):
    """`aliasing.alignment.check_aligned` of a frame made elsewhere against our bilinear frame
    of the scene and its u- and v-flipped variants, under the scene's absolute ceiling (our
    `bracket_frames` and the textures' contrast); raises AlignmentError naming the mismatch.
    ``check=False``: the diagnosis alone (`aliasing.alignment.diagnose`), nothing raised."""
    from aliasing.alignment import check_aligned, diagnose

    variants = {"texture v flipped": own_bilinear(scene, fragments, flip_v=True),
                "texture u flipped": own_bilinear(scene, fragments, flip_u=True)}
    kw = dict(coverage=coverage, variants=variants, brackets=bracket_frames(scene, fragments), contrast=scene_contrast(scene))
    if not check:
        return diagnose(image, own_bilinear(scene, fragments), fragments.mask, **kw)
    return check_aligned(image, own_bilinear(scene, fragments), fragments.mask, what=what, **kw)


def check_fragments(scene, fragments: Fragments) -> None:
    """Refuse ``fragments`` that cannot be this scene's: another frame size than its camera's, or
    objects or triangles it does not have (a study's fragments handed to another scenario would
    shade, and return a frame of, the other scene). FilterError naming what differs."""
    cam = scene.camera
    h, w = fragments.shape
    fix = "pass fragments rasterized from this scene (or none: render rasterizes it)"
    if (h, w) != (cam.height, cam.width):
        raise FilterError(f"render(fragments=...): the fragments are {w}x{h} but the scene's camera renders {cam.width}x{cam.height}; {fix}")
    objs = np.asarray(fragments.source_object)
    if objs.size and (int(objs.max()) >= len(scene.objects) or int(objs.min()) < 0):
        raise FilterError(f"render(fragments=...): the fragments hold object {int(objs.max())}, the scene has {len(scene.objects)} objects; {fix}")
    tris = np.asarray(fragments.source_triangle)
    if tris.size:
        counts = np.array([len(o.mesh.triangles) for o in scene.objects])[objs]
        if np.any(tris >= counts) or int(tris.min()) < 0:
            k = int(np.argmax(tris >= counts))
            raise FilterError(f"render(fragments=...): the fragments hold triangle {int(tris[k])} of object {int(objs[k])}, "
                              f"which has {int(counts[k])}; {fix}")


def render(scene, *, filter_name: str | None = None, interpolation: str | None = None, reference_samples: int | None = None,
           plan=None, options=None, fragments: Fragments | None = None, diagnostics: bool = False, check: bool = True,
           buffers: FrameBuffers | None = None) -> Frame:
    """Render a `Scene` with its render settings (``filter_name``/``interpolation``/``options``
    override them): the one way a frame is made (the CLI, studies, the report, the views and the
    distortion statistics all call it). ``options``: a `FilterOptions`, or a mapping read as a
    scene's ``render.options`` table (`aliasing.methods.parse_options`: the filter's own options
    and the shared ones it honours); a filter's own options take their declared defaults where unset.

    ``filter_name="reference"`` renders the ground truth (`aliasing.reference`): exact, with
    ``reference_samples`` sub-scanlines per cell boundary (default `DEFAULT_SAMPLES`) where a pixel
    falls back. The frame follows
    ``plan`` (default: `aliasing.plan.make_plan` for this scene and filter; `Plan.full()` forces
    every effect on) and reports its stage counters. ``fragments``: shade these instead of
    rasterizing again (a study shades every method of a scenario from one rasterization; they must
    be the scene's, with the Jacobian where the filter reads it: `check_fragments` refuses another
    frame size, objects or triangles). ``diagnostics``: fill
    ``Frame.diagnostics`` with the filter's per-pixel diagnostics (covered-pixel order; the
    reference's ``coverage`` and ``error_bound`` are (H, W) maps). A reference frame's counters
    carry ``reference_fallback_pixels``, ``reference_error_bound`` (the largest per-pixel bound,
    0 when every pixel is exact) and ``reference_edge_pixels`` (pixels partly covered).


    A peer (``gl:...``, ``oiio:...``, ``mitsuba:...``; `aliasing.methods`) draws the same scene
    itself; a missing peer fails here, before any work, naming the extra. Its frame keeps our
    fragments (the metrics compare on our coverage) and, with ``check``, must line up with our own
    bilinear frame of the scene (`check_peer_frame`: coverage, handedness, v direction, pixel
    centres), else an AlignmentError names the mismatch; ``Frame.alignment`` holds the check.
    Its timings: "shade" the peer's frame alone, "setup" its context, uploads and MIP builds.

    ``buffers`` (`aliasing.raster.FrameBuffers`): rasterize and shade into this reused memory,
    as a renderer keeps its framebuffer between frames (no page faults of a new G-buffer and
    image every frame); the frame returned is overwritten by the next one made with the same
    buffers. A peer or the reference allocates its own image.
    """
    from aliasing.reference import DEFAULT_SAMPLES, reference_image

    settings = scene.render
    method = parse_method(filter_name or settings.filter)  # unknown names fail before any work
    name = method.name
    where = "render.options" if options is None else "options"
    if options is None:
        options = settings.options
    elif isinstance(options, Mapping):  # a table as in a scene file, checked for this method
        options = parse_options(name, options, where)
    if method.kind == "peer":  # a missing peer or an option it would ignore fails before any work too
        require_method(name)
        check_options(name, options, where)
    elif method.kind == "filter":
        # another filter's own option fails here, naming this one's; except where the scene's
        # options, made for the scene's filter, meet another (``--filter``): like the shared ones
        # that filter does not read, they are left out
        overridden = where == "render.options" and name != settings.filter
        options = options.for_filter(get_descriptor(name), where, strict=not overridden)
    meshes = [o.mesh for o in scene.objects]
    textures = [scene.textures[o.texture] for o in scene.objects]
    if fragments is not None:
        check_fragments(scene, fragments)
    counters = {}
    t0 = time.perf_counter()
    if fragments is None:
        from aliasing.plan import make_plan

        plan = plan or make_plan(scene, filter_name=name, diagnostics=diagnostics)
        fragments = rasterize(meshes, scene.camera, interpolation or settings.interpolation,
                              jacobian=plan.on("footprints"), extras=False,
                              perspective_auto=not plan.forced, depth_test=plan.on("z_buffer"), counters=counters, buffers=buffers)
    frags = fragments
    if plan is not None and plan.forced:  # the full path: every pyramid and table built, whether read or not
        for t in textures:
            t.mip(options.linear_light).nbytes()
            t.rip(options.linear_light).nbytes()
            t.sat()
    t1 = time.perf_counter()
    diag = {}
    if method.kind == "peer":
        peer = method.family.draw(scene, method.mode, frags, options)
        alignment = check_peer_frame(scene, frags, peer.image, peer.coverage, f"the {name} frame") if check else None
        counters["reference_pixels"] = 0
        counters["peer_pixels"] = int(peer.coverage.sum())
        timings = {"raster": t1 - t0, "shade": peer.timings["shade"], "setup": peer.timings.get("setup", 0.0)}
        return Frame(np.asarray(peer.image, dtype=np.float64), frags, name, timings, counters, plan, diag, alignment)
    if name == "reference":
        rstats = {}
        image = reference_image(frags, meshes, scene.camera, textures, settings.background, samples=reference_samples or DEFAULT_SAMPLES,
                                stats=rstats)
        counters["reference_pixels"] = int(frags.mask.sum())
        # what the ground truth could not integrate exactly, and its largest error bound (0: exact)
        counters["reference_fallback_pixels"] = rstats["fallbacks"]
        counters["reference_error_bound"] = rstats["max_error_bound"]
        counters["reference_edge_pixels"] = rstats["edge_pixels"]
        if diagnostics:  # (H, W) maps, not covered-pixel order: the reference shades partly covered pixels too
            diag["coverage"] = rstats["coverage"]
            diag["error_bound"] = rstats["error_bound"]
    else:
        image = shade(frags, textures, name, options, settings.background, meshes=meshes, camera=scene.camera,
                      diagnostics=diag if diagnostics else None, buffers=buffers)
        counters["reference_pixels"] = 0
    t2 = time.perf_counter()
    built = [t.built() for t in textures]
    counters["pyramid_levels"] = sum(b["mip_levels"] for b in built)
    counters["rip_levels"] = sum(b["rip_levels"] for b in built)
    counters["sat_tables"] = sum(b["sat_tables"] for b in built)
    return Frame(image, frags, name, {"raster": t1 - t0, "shade": t2 - t1}, counters, plan, diag)
