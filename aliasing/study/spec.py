"""Study files (TOML): the axes of a sweep, the filters, the metrics and the tolerances.

::

    [scene]                     # fixed for the whole study
    fov_y = 60
    plane_size = 40             # world units
    repeats = 20                # texture repeats across the plane

    [axes]                      # every combination is a scenario
    distance = [2, 4, 8]        # or { geometric = [1, 64, 7] }: start, stop, count
    obliquity = [0, 60, 80, 85, 89]
    rotation = [0, 30]
    texture_size = [256]
    checks = [16]
    resolution = [128]

    [[filters]]                 # a name, or a table with options and a label
    name = "trilinear"
    [[filters]]
    name = "aniso"
    label = "aniso 4x"
    options = { max_aniso = 4 }

    [metrics]
    compute = ["aliasing_error", "moire", "blur", "rmse", "psnr", "ssim", "flicker"]
    flicker_frames = 4
    repeats = 3                 # timing: best of this many

    [tolerances]                # for `aliasing check`: absolute, per metric
    aliasing_error = 1e-6
"""

from __future__ import annotations

import itertools
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from aliasing.errors import AliasingError, StudyError, suggest
from aliasing.filters import FilterOptions
from aliasing.render import METHODS

__all__ = ["Study", "FilterSpec", "load_study", "parse_study", "METRICS", "AXES"]

METRICS = ("aliasing_error", "moire", "blur", "rmse", "psnr", "ssim", "delta_e", "flicker", "uv_error")
AXES = ("distance", "obliquity", "rotation", "texture_size", "checks", "resolution", "subdivisions", "interpolation")
_AXIS_DEFAULTS = {"distance": [4.0], "obliquity": [60.0], "rotation": [0.0], "texture_size": [256], "checks": [16], "resolution": [128],
                  "subdivisions": [1], "interpolation": ["perspective"]}
_INTEGER_AXES = ("texture_size", "checks", "resolution", "subdivisions")


@dataclass(frozen=True)
class FilterSpec:
    name: str
    options: FilterOptions = field(default_factory=FilterOptions)
    label: str = ""

    @property
    def key(self) -> str:
        return self.label or self.name


@dataclass(frozen=True)
class Study:
    name: str
    scene: dict
    axes: dict
    filters: tuple
    metrics: tuple
    flicker_frames: int = 4
    repeats: int = 3
    tolerances: dict = field(default_factory=dict)
    save_frames: bool = False

    def scenarios(self) -> list[dict]:
        """Every combination of the axes, as dicts (the study's scenarios)."""
        names = list(self.axes)
        return [dict(zip(names, combo)) for combo in itertools.product(*(self.axes[n] for n in names))]


def _fail(src, where, msg):
    raise StudyError(f"{src}: {where} {msg}")


def _axis(src, name, value):
    where = f"axes.{name}"
    if name == "interpolation":
        if not isinstance(value, list) or not value or any(v not in ("perspective", "affine") for v in value):
            _fail(src, where, f"must be a list of \"perspective\" and/or \"affine\", got {value!r}")
        return list(value)
    if isinstance(value, dict):
        if set(value) != {"geometric"} or not isinstance(value["geometric"], list) or len(value["geometric"]) != 3:
            _fail(src, where, "must be a list of values or { geometric = [start, stop, count] }")
        a, b, n = value["geometric"]
        if not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in (a, b, n)) or a <= 0 or b <= 0 or n < 1 or n != int(n):
            _fail(src, where, f"geometric needs start > 0, stop > 0 and a whole count >= 1, got {value['geometric']}")
        value = [float(x) for x in np.geomspace(a, b, int(n))]
    if not isinstance(value, list) or not value:
        _fail(src, where, f"must be a non-empty list of numbers, got {value!r}")
    for x in value:
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
            _fail(src, where, f"must hold finite numbers, got {x!r}")
    if name in _INTEGER_AXES:
        if any(float(x) != int(x) or x < 1 for x in value):
            _fail(src, where, f"must hold whole numbers >= 1, got {value}")
        value = [int(x) for x in value]
        if name in ("resolution", "texture_size") and max(value) > 8192:
            _fail(src, where, f"must be at most 8192, got {max(value)}")
        if name == "subdivisions" and max(value) > 1024:
            _fail(src, where, f"must be at most 1024 quads per side, got {max(value)}")
    else:
        value = [float(x) for x in value]
    if name == "obliquity" and any(not 0 <= x <= 90 for x in value):
        _fail(src, where, f"must be degrees in [0, 90], got {value}")
    if name == "distance" and any(x <= 0 for x in value):
        _fail(src, where, f"must be > 0, got {value}")
    return value


def parse_study(data: dict, *, source: str = "<study>", name: str = "study") -> Study:
    allowed = ("scene", "axes", "filters", "metrics", "tolerances", "output")
    for key in data:
        if key not in allowed:
            _fail(source, key, f"is not a known section{suggest(key, allowed)}; valid: {', '.join(allowed)}")
    scene = {"fov_y": 60.0, "plane_size": 40.0, "repeats": 20.0}
    for key, val in data.get("scene", {}).items():
        if key not in scene:
            _fail(source, f"scene.{key}", f"is not a known key{suggest(key, scene)}; valid: {', '.join(scene)}")
        if isinstance(val, bool) or not isinstance(val, (int, float)) or not val > 0:
            _fail(source, f"scene.{key}", f"must be a number > 0, got {val!r}")
        scene[key] = float(val)
    if not scene["fov_y"] < 180:
        _fail(source, "scene.fov_y", f"must be < 180 degrees, got {scene['fov_y']}")
    axes_in = data.get("axes", {})
    for key in axes_in:
        if key not in AXES:
            _fail(source, f"axes.{key}", f"is not a known axis{suggest(key, AXES)}; valid: {', '.join(AXES)}")
    axes = {n: _axis(source, n, axes_in.get(n, _AXIS_DEFAULTS[n])) for n in AXES}
    filters = []
    raw = data.get("filters", [{"name": m} for m in METHODS if m != "reference"])
    if not isinstance(raw, list) or not raw:
        _fail(source, "filters", "must be a non-empty list of [[filters]] tables")
    for k, f in enumerate(raw):
        where = f"filters[{k}]"
        if isinstance(f, str):
            f = {"name": f}
        if not isinstance(f, dict) or "name" not in f:
            _fail(source, where, "needs a name (e.g. name = \"trilinear\")")
        for key in f:
            if key not in ("name", "options", "label"):
                _fail(source, f"{where}.{key}", f"is not a known key{suggest(key, ['name', 'options', 'label'])}")
        if f["name"] not in METHODS:
            _fail(source, f"{where}.name", f"must be one of {', '.join(METHODS)}, got {f['name']!r}{suggest(f['name'], METHODS)}")
        try:
            opts = FilterOptions.from_mapping(f.get("options", {}), where=f"{where}.options")
        except AliasingError as e:
            _fail(source, where, f"is invalid: {e}")
        filters.append(FilterSpec(f["name"], opts, str(f.get("label", ""))))
    keys = [f.key for f in filters]
    if len(set(keys)) != len(keys):
        _fail(source, "filters", "has two entries with the same name and no distinct label; give each a label")
    met = data.get("metrics", {})
    for key in met:
        if key not in ("compute", "flicker_frames", "repeats", "save_frames"):
            _fail(source, f"metrics.{key}", f"is not a known key{suggest(key, ['compute', 'flicker_frames', 'repeats', 'save_frames'])}")
    compute = met.get("compute", [m for m in METRICS if m not in ("delta_e", "uv_error")])
    for m in compute:
        if m not in METRICS:
            _fail(source, "metrics.compute", f"names an unknown metric {m!r}{suggest(m, METRICS)}; valid: {', '.join(METRICS)}")
    frames = met.get("flicker_frames", 4)
    reps = met.get("repeats", 3)
    for nm, v, lo in (("flicker_frames", frames, 2), ("repeats", reps, 1)):
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            _fail(source, f"metrics.{nm}", f"must be a whole number >= {lo}, got {v!r}")
    tol = data.get("tolerances", {})
    for key, v in tol.items():
        if key not in METRICS + ("mean_lod", "texels_per_pixel"):
            _fail(source, f"tolerances.{key}", f"is not a metric{suggest(key, METRICS)}")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or v < 0:
            _fail(source, f"tolerances.{key}", f"must be a number >= 0, got {v!r}")
    return Study(name, scene, axes, tuple(filters), tuple(compute), frames, reps, {k: float(v) for k, v in tol.items()},
                 bool(met.get("save_frames", False)))


def load_study(path) -> Study:
    p = Path(path)
    if not p.is_file():
        raise StudyError(f"study file {str(p)!r} does not exist; give the path of a .toml study (see studies/)")
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as e:
        raise StudyError(f"{p}: malformed TOML: {e}") from None
    return parse_study(data, source=str(p), name=p.stem)
