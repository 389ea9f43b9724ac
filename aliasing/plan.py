"""The effect planner: compute only what a scene and its requested outputs call for, and say why.

`make_plan` decides each effect from the scene (camera, geometry, textures) and the outputs asked
for (the filter, diagnostics, metrics); `render` follows the plan, and `Plan.full()` forces every
effect on, which the tests use to show that skipping changes nothing:

- perspective correction: off for an orthographic camera; per triangle, skipped where the three
  depths are equal (perspective correction is then the identity);
- near-plane clipping: only triangles with a vertex behind the near plane (or outside the guard
  band) are cut; off when every vertex is in front;
- z-buffer: off when nothing can overlap (one object that is a plane or grid: a flat, injective
  parametrisation), on otherwise;
- footprints (the Jacobian) and derivatives: off for point and bilinear without diagnostics, and
  for the reference (it integrates the exact projective map instead);
- pyramids: MIP levels only for MIP-based filters and only those a frame touches (built lazily),
  none when no pixel minifies; RIP levels only for `rip`; the summed-area table only for `sat`;
- colour decoding: only for sRGB textures (once, when the texture is made);
- the reference and its sample count: only when the filter is `reference` or a metric needs it;
- temporal frames: only for the flicker metric.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

from aliasing.errors import AliasingError
from aliasing.methods import describe

__all__ = ["Effect", "Plan", "PlanError", "make_plan", "method_options", "EFFECTS", "REFERENCE_COST"]

#: Rough cost per covered pixel of the reference, in bilinear lookups (filters carry their own).
REFERENCE_COST = 10.0


class PlanError(AliasingError, KeyError):
    """A plan was asked about an effect it does not have."""


@dataclass(frozen=True)
class Effect:
    name: str
    on: bool
    reason: str
    cost: str = ""


@dataclass(frozen=True)
class Plan:
    """Which effects a frame computes: typed fields the renderer and the study read, and for
    each a reason and an expected cost (``notes``: (name, reason, cost) in print order).

    `Plan.full()` sets every field on; `Plan.union` is the plan that serves several (a study's
    scenario shades every filter from one rasterization)."""

    perspective: bool = True
    clipping: bool = True
    z_buffer: bool = True
    footprints: bool = True
    pyramids: bool = True
    rip_pyramid: bool = True
    sat_table: bool = True
    decode: bool = True
    reference: bool = True
    temporal: bool = True
    forced: bool = False
    notes: tuple = ()

    def on(self, name: str) -> bool:
        if name not in EFFECTS:
            raise PlanError(f"no effect {name!r} in the plan; effects: {', '.join(EFFECTS)}")
        return bool(getattr(self, name))

    @property
    def effects(self) -> tuple:
        why = {n: (r, c) for n, r, c in self.notes}
        out = [Effect(n, self.on(n), *why.get(n, ("forced on" if self.forced else "", ""))) for n in EFFECTS]
        if "shading" in why:
            out.append(Effect("shading", True, *why["shading"]))
        return tuple(out)

    @classmethod
    def full(cls) -> "Plan":
        """Every effect on, unconditionally (the reference path the plan is checked against)."""
        return cls(**{n: True for n in EFFECTS}, forced=True)

    @classmethod
    def union(cls, plans) -> "Plan":
        """Each effect on where any of ``plans`` has it on (the first plan's reasons)."""
        plans = list(plans)
        merged = {n: any(p.on(n) for p in plans) for n in EFFECTS}
        return replace(plans[0], **merged, forced=any(p.forced for p in plans))

    def __str__(self) -> str:
        w = max(len(e.name) for e in self.effects)
        lines = [f"{'effect':{w}s}  on?  why" + " " * 58 + "expected cost"]
        for e in self.effects:
            lines.append(f"{e.name:{w}s}  {'on ' if e.on else 'off'}  {e.reason:62s} {e.cost}")
        return "\n".join(lines)


#: The planned effects, in print order (every boolean field of `Plan` but ``forced``).
EFFECTS = tuple(f.name for f in fields(Plan) if f.type in (bool, "bool") and f.name != "forced")


def _flat_injective(obj) -> bool:
    return obj.description.get("type") in ("checker_plane", "grid", "plane")


def make_plan(scene, *, filter_name: str | None = None, diagnostics: bool = False, metrics=(), temporal_frames: int = 0) -> Plan:
    """The plan for rendering ``scene`` with ``filter_name`` (default: the scene's) and the
    requested outputs (``diagnostics``, study ``metrics``, ``temporal_frames`` for flicker)."""
    name = filter_name or scene.render.filter
    cam = scene.camera
    px = cam.width * cam.height
    meshes = [o.mesh for o in scene.objects]
    n_tri = sum(m.n_triangles for m in meshes)
    eff = []
    # perspective correction
    if not cam.is_perspective:
        eff.append(Effect("perspective", False, "orthographic camera: screen barycentrics are the world ones", "0"))
    else:
        const = 0
        for m in meshes:
            z = cam.to_camera(m.positions)[:, 2][m.triangles]
            const += int(np.sum((z[:, 0] == z[:, 1]) & (z[:, 1] == z[:, 2])))
        if const == n_tri:
            eff.append(Effect("perspective", False, f"all {n_tri} triangles have constant depth: the formula is the identity", "0"))
        else:
            eff.append(Effect("perspective", True, f"perspective camera; {const} of {n_tri} triangles have constant depth and skip it",
                              f"~{px} px x 1 division"))
    # clipping
    behind = 0
    for m in meshes:
        z = cam.to_camera(m.positions)[:, 2][m.triangles]
        behind += int(np.sum((z < cam.near).any(axis=1)))
    eff.append(Effect("clipping", behind > 0, f"{behind} of {n_tri} triangles reach behind the near plane" if behind else
                      "every vertex is in front of the near plane", f"{behind} triangles cut" if behind else "0"))
    # z-buffer
    single = len(scene.objects) == 1 and _flat_injective(scene.objects[0])
    eff.append(Effect("z_buffer", not single, "one flat plane or grid: no two fragments can overlap" if single else
                      f"{len(scene.objects)} objects or a general mesh: fragments may overlap", "0" if single else f"~{px} depth tests"))
    # footprints, pyramids and tables: what the filter's descriptor says it reads
    desc = None if name == "reference" else describe(name)
    need_j = desc is not None and (desc.footprint or diagnostics)
    why = ("the reference integrates the exact projective map" if desc is None else f"{name} ignores the footprint") if not need_j else \
        (f"{name} chooses levels from the Jacobian" if desc.footprint else "diagnostics asked for")
    eff.append(Effect("footprints", need_j, why, f"~{px} Jacobians" if need_j else "0"))
    reads = desc.reads if desc is not None else frozenset()
    mip, rip, sat = "mip" in reads, "rip" in reads, "sat" in reads
    eff.append(Effect("pyramids", mip, "MIP levels built lazily: only those the frame touches (none if nothing minifies)"
                      if mip else f"{name} reads no MIP levels", "<= 4/3 x texture" if mip else "0"))
    eff.append(Effect("rip_pyramid", rip, f"{name} reads RIP levels (lazily)" if rip else f"{name} reads no RIP map",
                      "<= 4 x texture" if rip else "0"))
    eff.append(Effect("sat_table", sat, f"{name} reads a summed-area table" if sat else f"{name} reads no summed-area table",
                      "~2 x texture (float64)" if sat else "0"))
    # colour decoding
    srgb = sorted(n for n, t in scene.textures.items() if t.encoding == "srgb")
    eff.append(Effect("decode", bool(srgb), f"sRGB textures decoded once to linear light: {', '.join(srgb)}" if srgb else
                      "every texture is linear already", "once per texel" if srgb else "0"))
    # reference
    need_ref = name == "reference" or any(m for m in metrics)
    from aliasing.reference import DEFAULT_SAMPLES

    eff.append(Effect("reference", need_ref, ("the filter is the reference" if name == "reference" else f"metrics {', '.join(metrics)} compare with it")
                      + f"; exact, stratified fallback {DEFAULT_SAMPLES} sub-scanlines per cell row" if need_ref else "no metric asks for the ground truth",
                      f"~{REFERENCE_COST:.0f} bilinear lookups / px" if need_ref else "0"))
    temporal = "flicker" in metrics and temporal_frames > 1
    eff.append(Effect("temporal", temporal, f"flicker needs {temporal_frames} frames under sub-pixel motion" if temporal else
                      "no flicker metric: one frame", f"{temporal_frames} x (frame + reference)" if temporal else "0"))
    cost = REFERENCE_COST if desc is None else desc.cost
    eff.append(Effect("shading", True, f"{name}", f"~{cost * px / 1e6:.2f} M bilinear-lookup equivalents"))
    return Plan(**{e.name: e.on for e in eff if e.name in EFFECTS}, notes=tuple((e.name, e.reason, e.cost) for e in eff))


def method_options(name: str) -> str:
    """What ``aliasing plan --filter NAME`` lists of a method: its descriptor (summary, citation,
    what it reads, storage, cost, diagnostics) and every option it takes, shared (those it
    honours) and its own, with type, allowed values, default and doc; then the shared options it
    refuses (set away from their defaults in a study or scene file)."""
    from aliasing.filters.options import SHARED_OPTIONS
    from aliasing.methods import honoured_options, parse_method

    m = parse_method(name)
    if m.kind == "reference":
        return "reference: the exact area average of the texture over each pixel; it takes no options (any set are ignored)"
    d = describe(m.name)
    lines = [f"{m.name}: {d.summary}" if d.summary else m.name]
    if d.citation:
        lines.append(f"  from: {d.citation}")
    lines.append(f"  reads: {', '.join(sorted(d.reads)) or 'the texture only'}; storage {d.storage} x texture; "
                 f"~{d.cost:g} bilinear lookups / px; diagnostics: {', '.join(d.diagnostics) or 'none'}")
    honoured = honoured_options(m.name)
    rows = [("shared", o) for o in SHARED_OPTIONS if o.name in honoured] + [("own", o) for o in getattr(d, "options", ())]
    if rows:
        table = [("option", "kind", "type", "allowed", "default", "doc")]
        table += [(x["name"], kind, x["type"], x["allowed"], x["default"], x["doc"]) for kind, x in ((k, o.describe()) for k, o in rows)]
        w = [max(len(r[i]) for r in table) for i in range(5)]
        lines.append("")
        lines += ["  ".join(f"{c:{w[i]}s}" for i, c in enumerate(r[:5])) + "  " + r[5] for r in table]
    else:
        lines.append("  options: none")
    ignored = [o.name for o in SHARED_OPTIONS if o.name not in honoured]
    if ignored:
        lines.append(f"\nnot honoured (refused when set away from the default): {', '.join(ignored)}")
    return "\n".join(lines)
