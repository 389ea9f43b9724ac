"""Compiling a study's kernels before any cell is timed.

numba compiles a kernel the first time it is called and keeps the machine code in its on-disk
cache (``cache=True``). A study must neither time that compilation nor pay it once per worker
process, so a run goes in three steps:

1. the parent compiles what every method shares (rasterizer, pyramid build), on a miniature of
   the study's first scenario (8 x 8 pixels, every other parameter the same, so the kernels see
   the same argument types as the cells);
2. the methods' own kernels are compiled in groups that share nothing (`units_for`: the filters'
   descriptors say which share kernels), spread over the
   worker processes so that two cores compile at once, each kernel in exactly one process;
3. every worker runs the whole miniature once before its first cell (`ensure_warm`), which loads
   the compiled code from the cache; anything still compiled there is recorded, so a gap in the
   groups shows up in ``benchmarks/bench_first_run.py`` instead of in a cell's time.

Each step records what it compiled (`aliasing.jit.CompileLog`), so "no kernel compiled twice" can be checked.
"""

from __future__ import annotations

import dataclasses
import time

from aliasing.jit import compile_log

__all__ = ["miniature", "prepare", "compile_unit", "ensure_warm", "units_for"]

#: The reference's compile cost in seconds (filters carry theirs in their descriptors).
_REFERENCE_COST = 21.0  # measured 2026-12-14 after the silhouette-exact reference (was 17)


def miniature(study):
    """(study, scenario): the study's first scenario at 8 x 8 pixels with one timing repeat and
    two flicker frames: the same code paths and argument types as its cells, in milliseconds."""
    scenario = dict(study.scenarios()[0])
    scenario["resolution"] = 8
    mini = dataclasses.replace(study, repeats=1, flicker_frames=min(study.flicker_frames, 2), save_frames=False)
    return mini, scenario


def units_for(study) -> list[tuple]:
    """The study's methods in compile groups (filters sharing a descriptor's ``compile_group``
    share kernels; the reference is its own), costliest first, to spread over processes."""
    from aliasing.methods import describe

    groups, cost = {}, {}
    for name in dict.fromkeys([f.name for f in study.filters if f.name != "reference"]):
        d = describe(name)  # a peer's group is its family (nothing of ours to compile; it starts its renderer)
        groups.setdefault(d.compile_group, []).append(name)
        cost[d.compile_group] = max(cost.get(d.compile_group, 0.0), d.compile_cost)
    out = [(tuple(g), cost[k]) for k, g in groups.items()] + [(("reference",), _REFERENCE_COST)]
    return [g for g, _ in sorted(out, key=lambda gc: -gc[1])]


def _mini_fragments(study):
    from aliasing.study.cells import scenario_fragments

    mini, scenario = miniature(study)
    return mini, scenario, scenario_fragments(mini, scenario)


def prepare(study) -> None:
    """Step 1, in the parent: compile the kernels every method shares (the rasterizer with the
    cells' options, the pyramid build, the parallel drivers' helpers, the fragments' ids and
    Jacobian made on first use, and the renderer's default gather -> sample -> scatter path that
    every filter without a fused pass goes through)."""
    import numpy as np

    from aliasing.jit import n_chunks
    from aliasing.raster.fragments import fill_uncovered, gather_rows, scatter_rows

    compile_log()
    _, _, (scene, frags, _plan) = _mini_fragments(study)
    tex = scene.textures[scene.objects[0].texture]
    tex.mip(True).packed(1)  # builds level 1: the 2x2 box kernel
    n_chunks(1)
    idx = frags.pixel_indices()
    image = np.zeros(frags.shape + (3,))
    fill_uncovered(image, frags.mask, np.zeros(3))
    scatter_rows(image, idx, gather_rows(frags.uv, idx)[:, [0, 1, 1]].copy())
    frags.texel_jacobian(tex.width, tex.height)
    # made on first use from the rasterizer's output, as the metrics read them (ids, the full Jacobian)
    frags.object_id
    frags.duv


def compile_unit(study, names) -> tuple[list[str], float]:
    """Step 2: compile one group of methods on the miniature; returns what this call compiled and
    the seconds it took."""
    from aliasing.render import render
    from aliasing.study.cells import method_frame

    log = compile_log()
    before, t0 = len(log.compiled), time.perf_counter()
    mini, _, (scene, frags, _plan) = _mini_fragments(study)
    specs = {f.name: f for f in study.filters}
    for name in names:
        spec = specs.get(name)
        method_frame(scene, spec, frags, name=name)
        render(scene, filter_name=name)  # the renderer's fused passes (the report and the views render through it)
    return log.compiled[before:], time.perf_counter() - t0


_WARM: set = set()


def ensure_warm(study) -> list[str]:
    """Step 3, once per process and study: the whole miniature (every method, metric and flicker
    frame), so that no timed call compiles or loads code. Returns what had still to be compiled."""
    key = (tuple(f.key for f in study.filters), tuple(study.metrics), study.flicker_frames > 1, repr(study.scene))
    if key in _WARM:
        return []
    from aliasing.study.cells import run_scenario

    log = compile_log()
    before = len(log.compiled)
    mini, scenario = miniature(study)
    run_scenario(mini, scenario, list(mini.filters))
    _WARM.add(key)
    return log.compiled[before:]
