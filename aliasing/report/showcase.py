"""The report's showcase: one scenario (`aliasing.study.analysis.showcase_scenario`) rendered large
enough to see, every method from one rasterization, and the region where the methods differ most.

`render_showcase` makes the frames (through `aliasing.render.render`, the one frame path) at
`SHOWCASE_MIN_RESOLUTION` or the study's resolution if larger, the per-pixel maps the filters'
descriptors declare, and picks the crop (`differ_most`). The image strip draws rows of per-pixel
maps over that crop: the frames themselves, then one row per entry of `STRIP_ROWS` (the signed
difference to the reference first). A further per-pixel map (a perceptual error map, an
interior/edge mask) is one more function in the `STRIP_ROWS` tuple (or passed to `strip_rows`):
it receives the `Showcase` and returns its `StripRow`; nothing else changes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

__all__ = ["SHOWCASE_MIN_RESOLUTION", "PixelMap", "StripRow", "Showcase", "render_showcase", "differ_most", "difference_row",
           "STRIP_ROWS", "strip_rows", "shown_extent", "flip_row", "edge_row", "agreement", "AGREE_WITHIN"]

#: Two frames agree at a pixel when no channel differs by more than this (linear light; one step of
#: an 8-bit channel, as the GL peer tests count agreement).
AGREE_WITHIN = 1 / 255
#: The strip shows the edge-pixel row only where edges cover at least this fraction of the crop.
EDGE_ROW_MIN = 0.02

#: The showcase renders at least this many pixels a side, whatever the study's resolution.
SHOWCASE_MIN_RESOLUTION = 512
#: The crop is this fraction of the frame's height and width (a wide box: grazing planes are wide).
CROP_FRACTION = (1 / 8, 1 / 4)
#: A crop must lie on the surface: at least this fraction of its pixels covered.
CROP_COVERAGE = 0.95


@dataclass(frozen=True)
class PixelMap:
    """One per-pixel map of the strip: an (H, W) array (NaN: nothing to show), its colour map and
    range."""

    image: np.ndarray
    cmap: str = "PuOr"
    vmin: float = -0.5
    vmax: float = 0.5


@dataclass(frozen=True)
class StripRow:
    """A row of the image strip: its title, {method: PixelMap} (methods without one get an empty
    panel), and the colour bar's label."""

    title: str
    maps: dict
    label: str = ""


@dataclass
class Showcase:
    """The showcase scenario's frames: ``frames`` {label: (H, W, 3) linear light}, the reference,
    the coverage mask, ``maps`` {title: (array, cmap)} of the filters' diagnostics, the crop ``box``
    (r0, r1, c0, c1), ``skipped`` {method: why} for the table's methods that cannot be rendered
    here (frames made elsewhere, peers), and the resolution."""

    scenario: dict
    resolution: int
    reference: np.ndarray
    mask: np.ndarray
    frames: dict
    maps: dict
    box: tuple
    skipped: dict = field(default_factory=dict)
    fragments: object = None
    scene: object = None
    #: label -> method, for the labels of option sweeps (``aniso[max_aniso=4]`` -> ``aniso``)
    methods: dict = field(default_factory=dict)

    def crop(self, image):
        r0, r1, c0, c1 = self.box
        return image[r0:r1, c0:c1]


def shown_extent(mask, pad: float = 0.04) -> tuple:
    """(r0, r1, c0, c1): the rows and columns of the frame worth showing: the covered region's
    bounding box, ``pad`` of the frame larger on each side (a grazing plane's sky is background)."""
    h, w = mask.shape
    rows, cols = np.nonzero(mask.any(axis=1))[0], np.nonzero(mask.any(axis=0))[0]
    if not len(rows):
        return 0, h, 0, w
    pr, pc = int(round(pad * h)), int(round(pad * w))
    return max(0, rows[0] - pr), min(h, rows[-1] + 1 + pr), max(0, cols[0] - pc), min(w, cols[-1] + 1 + pc)


def _box_sums(a, bh, bw):
    """Sums of ``a`` over every bh x bw window (top-left corners), by an integral image."""
    s = np.zeros((a.shape[0] + 1, a.shape[1] + 1))
    s[1:, 1:] = np.cumsum(np.cumsum(a, axis=0), axis=1)
    return s[bh:, bw:] - s[:-bh, bw:] - s[bh:, :-bw] + s[:-bh, :-bw]


def differ_most(frames: dict, reference, mask, fraction=CROP_FRACTION) -> tuple:
    """(r0, r1, c0, c1) of the window (``fraction`` of the frame's height and width) where the
    methods differ most: the largest mean, over the window, of the per-pixel standard deviation
    across methods of their absolute luminance error; among windows at least `CROP_COVERAGE`
    covered (or as covered as any window is)."""
    from aliasing.metrics import luminance

    h, w = mask.shape
    bh, bw = max(1, int(round(h * fraction[0]))), max(1, int(round(w * fraction[1])))
    if not frames:
        r0, c0 = (h - bh) // 2, (w - bw) // 2
        return r0, r0 + bh, c0, c0 + bw
    y = luminance(reference)
    err = np.stack([np.abs(luminance(f) - y) for f in frames.values()])
    spread = np.where(mask, err.std(axis=0), 0.0)
    score = _box_sums(spread, bh, bw)
    cover = _box_sums(mask.astype(float), bh, bw) / (bh * bw)
    score = np.where(cover >= min(CROP_COVERAGE, cover.max()), score, -np.inf)
    r0, c0 = np.unravel_index(int(np.argmax(score)), score.shape)
    return int(r0), int(r0) + bh, int(c0), int(c0) + bw


def render_showcase(study: dict, scenario: dict, methods, *, resolution: int | None = None, background=(0.18, 0.18, 0.18)) -> Showcase:
    """The showcase: ``scenario`` (a row's axes) built by `aliasing.study.cells.scenario_data` at
    ``resolution`` (default: the larger of `SHOWCASE_MIN_RESOLUTION` and the study's), rasterized
    once, the reference and every method of ``methods`` that `aliasing.render.render` knows shaded
    from those fragments (with their diagnostics), and the crop where they differ most."""
    from aliasing.filters import FilterDescriptor, FilterOptions
    from aliasing.methods import describe
    from aliasing.plan import Plan, make_plan
    from aliasing.render import method_names, render
    from aliasing.scene import parse_scene
    from aliasing.study.cells import scenario_data

    res = int(resolution or max(SHOWCASE_MIN_RESOLUTION, int(scenario.get("resolution", 0))))
    scene = parse_scene(scenario_data(study["scene"], scenario, resolution=res, background=background, textures=study.get("textures")),
                        source="<report showcase>")
    known = set(method_names())
    # a label of the study's (an option sweep: aniso[max_aniso=4]) names its method and options
    specs = {(f.get("label") or f.get("name")): (f.get("name"), f.get("options") or {}) for f in study.get("filters") or []
             if isinstance(f, dict) and isinstance(f.get("name"), str)}
    method_of = {m: specs.get(m, (m, {}))[0] for m in methods}
    names = [m for m in methods if method_of[m] in known and method_of[m] != "reference"]
    plugged = {f: p for p in study.get("plugins") or [] if isinstance(p, dict) for f in p.get("filters", [])}

    def why(m):
        p = plugged.get(m)
        if p is None:
            return "not a method this toolkit renders (its frames were made elsewhere)"
        where = p.get("file") or p.get("module") or p.get("spec")
        return (f"a plug-in filter that is not installed here (the study loaded it from {where}; make it available, or name it "
                f"with --plugin, and write the report again)")

    skipped = {m: why(method_of[m]) for m in methods if method_of[m] not in known}
    # one rasterization with what every method shown needs (the Jacobian for the footprint filters)
    plan = Plan.union([make_plan(scene, filter_name=method_of.get(n, n), diagnostics=True) for n in names + ["reference"]])
    first = render(scene, filter_name="reference", plan=plan)
    frags, ref = first.fragments, first.image
    frames, maps = {}, {}
    for n in names:
        method, given = method_of[n], specs.get(n, (n, {}))[1]
        desc = describe(method)
        options = (FilterOptions.from_mapping(_plain_options(given), where=f"the study's options of {n}",
                                              descriptor=desc if isinstance(desc, FilterDescriptor) else None)
                   if given else FilterOptions())
        frame = render(scene, filter_name=method, options=options, fragments=frags, diagnostics=True)
        frames[n] = frame.image
        for key, title, cmap in describe(method).maps:  # every per-pixel map the method's descriptor declares (a peer's: none)
            img = np.full(frags.shape, np.nan)
            v = np.asarray(frame.diagnostics[key], float)
            img[frags.mask] = np.log2(np.clip(v, 1, 1e6)) if "log2" in title else v
            maps[title if n == method else f"{title} ({n})"] = (img, cmap)
    box = differ_most(frames, ref, frags.mask)
    return Showcase(scenario, res, ref, frags.mask, frames, maps, box, skipped, frags, scene, method_of)


def _plain_options(recorded: dict) -> dict:
    """A study.json filter's options as `FilterOptions.from_mapping` takes them: the shared fields
    away from nothing, and its own options from the recorded ``params`` pairs."""
    out = {k: v for k, v in recorded.items() if k != "params"}
    out.update({k: v for k, v in recorded.get("params") or ()})
    return out


def difference_row(show: Showcase) -> StripRow:
    """Each frame minus the reference (luminance, linear light) over the crop."""
    from aliasing.metrics import luminance

    y = luminance(show.reference)
    maps = {n: PixelMap(np.where(show.mask, luminance(f) - y, np.nan)) for n, f in show.frames.items()}
    return StripRow("frame - reference\n(luminance, linear light)", maps, "frame - reference")


def flip_row(show: Showcase) -> StripRow:
    """Each frame's per-pixel FLIP error against the reference (`aliasing.metrics.flip_map`:
    NVIDIA's perceptual difference, 0 = indistinguishable, 1 = most different)."""
    from aliasing.metrics import flip_map

    maps = {n: PixelMap(np.where(show.mask, flip_map(f, show.reference), np.nan), "magma", 0.0, 1.0) for n, f in show.frames.items()}
    return StripRow("FLIP error\n(perceptual, 0 to 1)", maps, "FLIP")


def edge_row(show: Showcase) -> StripRow | None:
    """Where the metrics' pixel sets lie (`aliasing.pixel_sets`): interior (the default set, what
    the tables measure) and edge pixels, with each frame's absolute error on the edge pixels only,
    so silhouette aliasing is seen apart from texture aliasing. None where edges are under
    `EDGE_ROW_MIN` of the crop (a row of empty panels says nothing)."""
    from aliasing.metrics import luminance
    from aliasing.pixel_sets import edge_mask

    if show.fragments is None:
        return None
    edges = edge_mask(show.fragments.object_id)
    r0, r1, c0, c1 = show.box
    if edges[r0:r1, c0:c1].mean() < EDGE_ROW_MIN:
        return None
    y = luminance(show.reference)
    maps = {n: PixelMap(np.where(edges, np.abs(luminance(f) - y), np.nan), "inferno", 0.0, 0.5) for n, f in show.frames.items()}
    return StripRow("|frame - reference|\non edge pixels only", maps, "|error| (edges)")


#: The strip's rows below the frames, in order: functions (Showcase) -> StripRow or None.
STRIP_ROWS: tuple[Callable, ...] = (difference_row, flip_row, edge_row)


def agreement(show: Showcase) -> list[dict]:
    """Each method that implements one of ours (its descriptor's ``closest``, e.g. a GL mode and
    our filter of the same rule) against that filter, on the showcase's covered pixels: the
    fraction of pixels within `AGREE_WITHIN` in every channel, the largest difference, and each
    one's RMS error against the reference."""
    from aliasing.methods import describe

    m = show.mask
    out = []
    for n, frame in show.frames.items():
        ours = getattr(describe(show.methods.get(n, n)), "closest", "")
        if not ours or ours == n or ours not in show.frames or not m.any():
            continue
        d = np.abs(frame[m] - show.frames[ours][m]).max(axis=1)
        rms = {k: float(np.sqrt(np.mean((show.frames[k][m] - show.reference[m]) ** 2))) for k in (n, ours)}
        out.append({"method": n, "ours": ours, "within": float(np.mean(d <= AGREE_WITHIN)), "max": float(d.max()),
                    "rmse": rms[n], "rmse_ours": rms[ours]})
    return out


def strip_rows(show: Showcase, rows=None) -> list:
    """The `StripRow` of every row function (default `STRIP_ROWS`) that has one for ``show``."""
    out = []
    for fn in STRIP_ROWS if rows is None else rows:
        row = fn(show)
        if row is not None:
            out.append(row)
    return out
