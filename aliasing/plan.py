"""The effect planner: compute only what a scene and its requested outputs call for, and say why.

`make_plan` decides each effect from the scene (camera, geometry, textures) and the outputs asked
for (the filter, diagnostics, metrics); `render` follows the plan, and `Plan.full()` forces every
effect on, which the tests use to show that skipping changes nothing:

- perspective correction: off for an orthographic camera; per triangle, skipped where the three
  depths are equal (the notes' formula is then the identity);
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

from dataclasses import dataclass

import numpy as np

from aliasing.filters import FOOTPRINT_FREE

__all__ = ["Effect", "Plan", "make_plan", "MIP_FILTERS"]

MIP_FILTERS = frozenset({"mip_nearest", "trilinear", "aniso", "ewa"})
#: Rough cost per covered pixel, in bilinear lookups, for the expected-cost column.
_COST = {"point": 0.3, "bilinear": 1.0, "mip_nearest": 1.5, "trilinear": 2.0, "rip": 4.0, "aniso": 8.0, "ewa": 20.0, "sat": 3.0, "reference": 10.0}


@dataclass(frozen=True)
class Effect:
    name: str
    on: bool
    reason: str
    cost: str = ""


@dataclass(frozen=True)
class Plan:
    effects: tuple
    forced: bool = False

    def on(self, name: str) -> bool:
        for e in self.effects:
            if e.name == name:
                return e.on
        raise KeyError(f"no effect {name!r} in the plan; effects: {', '.join(e.name for e in self.effects)}")

    @classmethod
    def full(cls) -> "Plan":
        """Every effect on, unconditionally (the reference path the plan is checked against)."""
        names = ("perspective", "clipping", "z_buffer", "footprints", "pyramids", "rip_pyramid", "sat_table", "decode", "reference", "temporal")
        return cls(tuple(Effect(n, True, "forced on") for n in names), forced=True)

    def __str__(self) -> str:
        w = max(len(e.name) for e in self.effects)
        lines = [f"{'effect':{w}s}  on?  why" + " " * 58 + "expected cost"]
        for e in self.effects:
            lines.append(f"{e.name:{w}s}  {'on ' if e.on else 'off'}  {e.reason:62s} {e.cost}")
        return "\n".join(lines)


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
    # footprints
    need_j = name not in FOOTPRINT_FREE and name != "reference" or (diagnostics and name not in ("reference",))
    why = (f"{name} ignores the footprint" if name in FOOTPRINT_FREE else "the reference integrates the exact projective map") if not need_j else \
        (f"{name} chooses levels from the Jacobian" if name not in FOOTPRINT_FREE else "diagnostics asked for")
    eff.append(Effect("footprints", need_j, why, f"~{px} Jacobians" if need_j else "0"))
    # pyramids and tables
    eff.append(Effect("pyramids", name in MIP_FILTERS, "MIP levels built lazily: only those the frame touches (none if nothing minifies)"
                      if name in MIP_FILTERS else f"{name} reads no MIP levels", "<= 4/3 x texture" if name in MIP_FILTERS else "0"))
    eff.append(Effect("rip_pyramid", name == "rip", "rip reads RIP levels (lazily)" if name == "rip" else "only the rip filter uses a RIP map",
                      "<= 4 x texture" if name == "rip" else "0"))
    eff.append(Effect("sat_table", name == "sat", "sat reads a summed-area table" if name == "sat" else "only the sat filter uses one",
                      "~2 x texture (float64)" if name == "sat" else "0"))
    # colour decoding
    srgb = sorted(n for n, t in scene.textures.items() if t.encoding == "srgb")
    eff.append(Effect("decode", bool(srgb), f"sRGB textures decoded once to linear light: {', '.join(srgb)}" if srgb else
                      "every texture is linear already", "once per texel" if srgb else "0"))
    # reference
    need_ref = name == "reference" or any(m for m in metrics)
    from aliasing.reference import DEFAULT_SAMPLES

    eff.append(Effect("reference", need_ref, ("the filter is the reference" if name == "reference" else f"metrics {', '.join(metrics)} compare with it")
                      + f"; exact, stratified fallback {DEFAULT_SAMPLES} sub-scanlines per cell row" if need_ref else "no metric asks for the ground truth",
                      f"~{_COST['reference']:.0f} bilinear lookups / px" if need_ref else "0"))
    temporal = "flicker" in metrics and temporal_frames > 1
    eff.append(Effect("temporal", temporal, f"flicker needs {temporal_frames} frames under sub-pixel motion" if temporal else
                      "no flicker metric: one frame", f"{temporal_frames} x (frame + reference)" if temporal else "0"))
    eff.append(Effect("shading", True, f"{name}", f"~{_COST.get(name, 1.0) * px / 1e6:.2f} M bilinear-lookup equivalents"))
    return Plan(tuple(eff))
