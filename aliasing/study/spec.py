"""Study files (TOML): the axes of a sweep, the filters, the metrics and the tolerances.

Every key, with its type, default and meaning, is in ``docs/file-reference.md``, generated from
the table the parser takes its keys from (`aliasing.file_reference`, with an example file); the
files in ``studies/`` are examples too. A study crosses the values of its ``[axes]`` into scenarios,
runs every ``[[filters]]`` entry (a name, options and a label; a list option value sweeps) on
each, computes ``[metrics]`` and gives ``aliasing check`` its ``[tolerances]``.

Textures: ``checker`` is the analytic checkerboard of the ``texture_size`` and ``checks`` axes;
every other name is a fixed texture: one of scikit-image's bundled photographs by its name
(``brick``, ``grass``, ``gravel``, ``text``, ``astronaut``, sRGB-encoded) or a ``[textures.NAME]``
table. A fixed texture's scenarios do not cross the ``texture_size`` and ``checks`` axes; their rows
carry 0 there (and the texture's own ``texture_width``/``texture_height``).

Pixel sets (`aliasing.pixel_sets`): the table's metric columns count the ``interior`` pixels
(covered, away from every silhouette); ``pixel_sets`` adds columns over the other sets, suffixed
(``rmse_edges``, ``pixels_edges``; ``rmse_all`` ...). Listing ``interior`` changes nothing.
"""

from __future__ import annotations

import itertools
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from aliasing import limits
from aliasing.errors import AliasingError, StudyError, suggest
from aliasing.file_reference import key_defaults, key_names
from aliasing.filters import FilterOptions, filter_names, get_descriptor
from aliasing.metrics import get_metric, metric_names
from aliasing.methods import check_method, is_peer, method_names, parse_options, unknown_message
from aliasing.pixel_sets import DEFAULT_PIXEL_SET, PIXEL_SETS
from aliasing.plugins import load_plugins
from aliasing.texture import BUNDLED_IMAGES

__all__ = ["Study", "FilterSpec", "load_study", "parse_study", "METRICS", "AXES", "StudyError", "CHECKER", "texture_table"]

#: Every metric a study can compute (the registry: `aliasing.metrics.METRICS`).
METRICS = tuple(metric_names())
# the sections' keys and defaults, in the order messages list them: the table that documents them (docs/file-reference.md)
AXES = key_names("study", "axes")
_AXIS_DEFAULTS = key_defaults("study", "axes")
_FILTER_KEYS = key_names("study", "filters[]")
#: The texture axis's name for the analytic checkerboard of the texture_size and checks axes.
CHECKER = "checker"
_INTEGER_AXES = ("texture_size", "checks", "resolution", "subdivisions")


@dataclass(frozen=True)
class FilterSpec:
    """One ``[[filters]]`` entry: the method, its options, and its label: the one given, else
    `auto_label` (the name, with the options that differ from the defaults: ``aniso[max_aniso=4]``).
    ``key``, the results' ``filter`` column, is the label or the name."""

    name: str
    options: FilterOptions = field(default_factory=FilterOptions)
    label: str = ""

    @property
    def key(self) -> str:
        return self.label or self.name


def _option_text(values: dict) -> str:
    def one(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        return format(v, ".12g") if isinstance(v, float) else str(v)

    return ", ".join(f"{k}={one(v)}" for k, v in values.items())


def auto_label(method: str, options: FilterOptions) -> str:
    """"" where every option is at its default (the key stays the name, as before options had
    labels of their own), else ``NAME[k=v, ...]`` over the options that differ (the shared ones in
    `FilterOptions` order, then the filter's own); the reference ignores options: always ""."""
    if method == "reference":
        return ""
    changed = options.non_defaults(get_descriptor(method) if method in filter_names() else None)
    return f"{method}[{_option_text(changed)}]" if changed else ""


def _option_sweep(src, where, values: dict, label: str) -> list:
    """[(label, options table)]: the table itself, or with list values (``sigma = [0.5, 1.0]``)
    one table per combination, a given label suffixed with the swept values (else ``""``: the
    entries get `auto_label` s)."""
    swept = {k: v for k, v in values.items() if isinstance(v, list)}
    if not swept:
        return [(label, values)]
    for k, v in swept.items():
        if not v:
            _fail(src, f"{where}.options.{k}", "is an empty list; give one value, or a list of the values to sweep")
    n = math.prod(len(v) for v in swept.values())
    if n > limits.MAX_STUDY_AXIS:
        _fail(src, f"{where}.options", f"sweeps {n} combinations; at most {limits.MAX_STUDY_AXIS} per [[filters]] entry")
    out = []
    for combo in itertools.product(*swept.values()):
        chosen = dict(zip(swept, combo, strict=True))
        out.append((f"{label}[{_option_text(chosen)}]" if label else "", {**values, **chosen}))
    return out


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
    pixel_sets: tuple = (DEFAULT_PIXEL_SET,)
    textures: dict = field(default_factory=dict)
    texture_digests: dict = field(default_factory=dict)
    #: the plug-ins the study file names (`aliasing.plugins.Plugin`), loaded when it was parsed
    plugins: tuple = ()
    #: method -> `aliasing.fingerprint.Fingerprint`, made when a run starts (`aliasing.study.cells.with_fingerprints`)
    fingerprints: dict = field(default_factory=dict, compare=False)

    def scenarios(self) -> list[dict]:
        """Every combination of the axes, as dicts (the study's scenarios)."""
        return list(self.iter_scenarios())

    def iter_scenarios(self):
        """The scenarios one at a time (a study's size is checked before they are listed). A
        fixed texture (any but ``checker``) does not cross the texture_size and checks axes: its
        scenarios carry 0 there."""
        names = list(self.axes)
        first = {n: self.axes[n][0] for n in ("texture_size", "checks") if n in self.axes}
        for combo in itertools.product(*(self.axes[n] for n in names)):
            s = dict(zip(names, combo))
            if s.get("texture", CHECKER) != CHECKER:
                if any(s[n] != v for n, v in first.items()):
                    continue
                s.update({n: 0 for n in first})
            yield s

    @property
    def n_scenarios(self) -> int:
        tex = self.axes.get("texture", [CHECKER])
        others = math.prod(len(v) for n, v in self.axes.items() if n not in ("texture", "texture_size", "checks"))
        crossed = math.prod(len(self.axes.get(n, [0])) for n in ("texture_size", "checks"))
        return others * (tex.count(CHECKER) * crossed + len(tex) - tex.count(CHECKER))

    @property
    def n_cells(self) -> int:
        return self.n_scenarios * len(self.filters)


def _fail(src, where, msg):
    raise StudyError(f"{src}: {where} {msg}")


def _axis(src, name, value):
    where = f"axes.{name}"
    if name == "texture":
        if not isinstance(value, list) or not value or any(not isinstance(v, str) or not v for v in value):
            _fail(src, where, f"must be a non-empty list of texture names (\"checker\", {', '.join(BUNDLED_IMAGES)} or a "
                              f"[textures.NAME] table), got {value!r}")
        if len(set(value)) != len(value):
            _fail(src, where, f"names a texture twice: {value}")
        return list(value)
    if name == "interpolation":
        if not isinstance(value, list) or not value or any(not isinstance(v, str) or v not in ("perspective", "affine") for v in value):
            _fail(src, where, f"must be a list of \"perspective\" and/or \"affine\", got {value!r}")
        return list(value)
    if isinstance(value, dict):
        if set(value) != {"geometric"} or not isinstance(value["geometric"], list) or len(value["geometric"]) != 3:
            _fail(src, where, "must be a list of values or { geometric = [start, stop, count] }")
        a, b, n = value["geometric"]
        if (not all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in (a, b, n))
                or a <= 0 or b <= 0 or n < 1 or n != int(n)):
            _fail(src, where, f"geometric needs finite start > 0, stop > 0 and a whole count >= 1, got {value['geometric']}")
        if n > limits.MAX_STUDY_AXIS:
            _fail(src, where, f"geometric count must be at most {limits.MAX_STUDY_AXIS}, got {n}")
        value = [float(x) for x in np.geomspace(a, b, int(n))]
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        _fail(src, where, f"must be a list of numbers, got the single number {value!r}; write [{value!r}]")
    if not isinstance(value, list) or not value:
        _fail(src, where, f"must be a non-empty list of numbers, got {value!r}")
    if len(value) > limits.MAX_STUDY_AXIS:
        _fail(src, where, f"must hold at most {limits.MAX_STUDY_AXIS} values, got {len(value)}")
    for x in value:
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
            _fail(src, where, f"must hold finite numbers, got {x!r}")
    if name in _INTEGER_AXES:
        if any(float(x) != int(x) or x < 1 for x in value):
            _fail(src, where, f"must hold whole numbers >= 1, got {value}")
        value = [int(x) for x in value]
        if name in ("resolution", "texture_size") and max(value) > limits.MAX_STUDY_RESOLUTION:
            _fail(src, where, f"must be at most {limits.MAX_STUDY_RESOLUTION}, got {max(value)}")
        if name == "subdivisions" and max(value) > limits.MAX_STUDY_SUBDIVISIONS:
            _fail(src, where, f"must be at most {limits.MAX_STUDY_SUBDIVISIONS} quads per side, got {max(value)}")
        if name == "checks" and max(value) > limits.MAX_CHECKS:
            _fail(src, where, f"must be at most {limits.MAX_CHECKS} checks per axis, got {max(value)}")
    else:
        value = [float(x) for x in value]
    if name == "obliquity" and any(not 0 <= x <= 90 for x in value):
        _fail(src, where, f"must be degrees in [0, 90], got {value}")
    if name == "distance" and any(not limits.MIN_LENGTH <= x <= limits.MAX_COORD for x in value):
        _fail(src, where, f"must be in [{limits.MIN_LENGTH:g}, {limits.MAX_COORD:g}] world units, got {value}")
    if name == "rotation" and any(abs(x) > 360 * 1000 for x in value):
        _fail(src, where, f"must be degrees within +-360000, got {value}")
    return value


def _table(src, data, key, what):
    v = data.get(key, {})
    if not isinstance(v, dict):
        _fail(src, key, f"must be a table ([{key}] with {what}), got {type(v).__name__} {v!r}")
    return v


def _names(src, where, value, what):
    """A list of strings; a lone string is refused rather than split into letters."""
    if isinstance(value, str):
        _fail(src, where, f"must be a list of {what}, got the string {value!r}; write [{value!r}]")
    if not isinstance(value, list) or any(not isinstance(v, str) for v in value):
        _fail(src, where, f"must be a list of {what} (strings), got {value!r}")
    return value


def texture_table(study, name: str) -> dict:
    """The scene-file table (`aliasing.scene.parse_texture`) of the study's fixed texture ``name``:
    its ``[textures.NAME]`` table, else the bundled scikit-image photograph of that name."""
    if name in study.textures:
        return dict(study.textures[name])
    return {"kind": "skimage", "image": name}


def _textures(src, data, base: Path):
    """The [textures.NAME] tables (file paths made absolute), each parsed once to refuse a bad one
    here, and the SHA-256 of every file they read (a changed file is a changed cell)."""
    import hashlib

    from aliasing.scene import parse_texture

    tables, digests = {}, {}
    for tname, t in _table(src, data, "textures", "[textures.NAME] tables").items():
        where = f"textures.{tname}"
        if tname == CHECKER:
            _fail(src, where, "is the axes' own checkerboard (texture_size, checks); give your texture another name")
        if not isinstance(t, dict):
            _fail(src, where, f"must be a table (kind = \"skimage\" or \"file\", ...), got {t!r}")
        t = dict(t)
        if t.get("kind") == "file" and isinstance(t.get("path"), str) and not Path(t["path"]).is_absolute():
            t["path"] = str((base / t["path"]).resolve())
        try:
            parse_texture(t, name=tname, source=src)
        except AliasingError as e:
            raise StudyError(str(e)) from None
        if t.get("kind") == "file":
            digests[tname] = hashlib.sha256(Path(t["path"]).read_bytes()).hexdigest()
        tables[tname] = t
    return tables, digests


def parse_study(data: dict, *, source: str = "<study>", name: str = "study", base: Path | str = ".") -> Study:
    allowed = key_names("study", "")
    for key in data:
        if key == "output":  # accepted and ignored once: the results folder was never the file's to choose
            _fail(source, key, "is not a study key: the results folder is given when the study runs, "
                               "`aliasing study FILE -o DIR` (default results/STUDY_NAME); remove it")
        if key not in allowed:
            _fail(source, key, f"is not a known section{suggest(key, allowed)}; valid: {', '.join(allowed)}")
    try:  # before the filters: a plug-in registers the names they may use
        plugins = load_plugins(data.get("plugins", []), base=base, where=f"{source}: plugins")
    except AliasingError as e:
        raise StudyError(str(e)) from None
    scene = key_defaults("study", "scene")
    bounds = {"fov_y": (0.0, 180.0), "plane_size": (limits.MIN_LENGTH, limits.MAX_COORD), "repeats": (0.0, limits.MAX_REPEATS)}
    for key, val in _table(source, data, "scene", ", ".join(scene)).items():
        if key not in scene:
            _fail(source, f"scene.{key}", f"is not a known key{suggest(key, scene)}; valid: {', '.join(scene)}")
        if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val) or not val > 0:
            _fail(source, f"scene.{key}", f"must be a finite number > 0, got {val!r}")
        lo, hi = bounds[key]
        if not lo <= val <= hi:
            _fail(source, f"scene.{key}", f"must be in [{lo:g}, {hi:g}], got {val!r}")
        scene[key] = float(val)
    if not scene["fov_y"] < 180:
        _fail(source, "scene.fov_y", f"must be < 180 degrees, got {scene['fov_y']}")
    axes_in = _table(source, data, "axes", "the axes' values")
    for key in axes_in:
        if key not in AXES:
            _fail(source, f"axes.{key}", f"is not a known axis{suggest(key, AXES)}; valid: {', '.join(AXES)}")
    axes = {n: _axis(source, n, axes_in.get(n, _AXIS_DEFAULTS[n])) for n in AXES}
    textures, digests = _textures(source, data, Path(base))
    for t in axes["texture"]:
        if t != CHECKER and t not in textures and t not in BUNDLED_IMAGES:
            known = [CHECKER, *BUNDLED_IMAGES, *textures]
            _fail(source, "axes.texture", f"names no texture: {t!r}{suggest(t, known)}; valid: {', '.join(known)} "
                                          f"(or add a [textures.{t}] table)")
    filters = []
    methods = method_names(peers=False)
    raw = data.get("filters", [{"name": m} for m in methods if m != "reference"])  # default: our own filters (peers are optional)
    if not isinstance(raw, list) or not raw:
        _fail(source, "filters", "must be a non-empty list of [[filters]] tables")
    for k, f in enumerate(raw):
        where = f"filters[{k}]"
        if isinstance(f, str):
            f = {"name": f}
        if not isinstance(f, dict) or "name" not in f:
            _fail(source, where, "needs a name (e.g. name = \"trilinear\")")
        if not isinstance(f["name"], str):
            _fail(source, f"{where}.name", f"must be a filter name (a string), got {f['name']!r}; one of {', '.join(methods)}")
        if not isinstance(f.get("options", {}), dict):
            _fail(source, f"{where}.options", f"must be a table of filter options (e.g. options = {{ max_aniso = 4 }}), got {f['options']!r}")
        if not isinstance(f.get("label", ""), str):
            _fail(source, f"{where}.label", f"must be a string, got {f['label']!r}")
        for key in f:
            if key not in _FILTER_KEYS:
                _fail(source, f"{where}.{key}", f"is not a known key{suggest(key, _FILTER_KEYS)}")
        try:
            method = check_method(f["name"])  # a filter, "reference" or a peer (gl:aniso16, oiio:trilinear, mitsuba:spp64)
        except AliasingError as e:
            _fail(source, f"{where}.name", f"is invalid: {e}" if is_peer(f["name"]) else unknown_message(f["name"]))
        for label, values in _option_sweep(source, where, f.get("options", {}), str(f.get("label", ""))):
            try:  # the filter's descriptor declares its own options: checked with the shared ones
                opts = parse_options(method, values, f"{where}.options")
            except AliasingError as e:
                raise StudyError(f"{source}: {e}" if f"{where}.options" in str(e) else f"{source}: {where}.options: {e}") from None
            filters.append(FilterSpec(method, opts, label or auto_label(method, opts)))
    keys = [f.key for f in filters]
    for key in keys:
        if keys.count(key) > 1:
            _fail(source, "filters", f"has two entries with the filter key {key!r} (the same name, options and label); "
                                     f"give each a distinct label, or different options")
    if all(f.name == "reference" for f in filters):
        _fail(source, "filters", "names only the reference, which every metric compares against; add a filter (e.g. name = \"trilinear\")")
    met_keys = list(key_names("study", "metrics"))
    met = _table(source, data, "metrics", ", ".join(met_keys))
    for key in met:
        if key not in met_keys:
            _fail(source, f"metrics.{key}", f"is not a known key{suggest(key, met_keys)}")
    sets = _names(source, "metrics.pixel_sets", met.get("pixel_sets", [DEFAULT_PIXEL_SET]), "pixel sets")
    for p in sets:
        if p not in PIXEL_SETS:
            _fail(source, "metrics.pixel_sets", f"names an unknown pixel set {p!r}{suggest(p, PIXEL_SETS)}; valid: {', '.join(PIXEL_SETS)}")
    sets = tuple([DEFAULT_PIXEL_SET] + [p for p in dict.fromkeys(sets) if p != DEFAULT_PIXEL_SET])
    compute = _names(source, "metrics.compute", met.get("compute", [m for m in METRICS if get_metric(m).default]), "metric names")
    if not compute:
        _fail(source, "metrics.compute", f"must name at least one metric, e.g. [\"rmse\"]; valid: {', '.join(METRICS)}")
    if len(set(compute)) != len(compute):
        _fail(source, "metrics.compute", f"names a metric twice: {compute}")
    for m in compute:
        if m not in METRICS:
            _fail(source, "metrics.compute", f"names an unknown metric {m!r}{suggest(m, METRICS)}; valid: {', '.join(METRICS)}")
    frames = met.get("flicker_frames", 4)
    reps = met.get("repeats", 3)
    for nm, v, lo, hi in (("flicker_frames", frames, 2, 64), ("repeats", reps, 1, 100)):
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            _fail(source, f"metrics.{nm}", f"must be a whole number in [{lo}, {hi}], got {v!r}")
    if not isinstance(met.get("save_frames", False), bool):
        _fail(source, "metrics.save_frames", f"must be true or false, got {met['save_frames']!r}")
    tol = _table(source, data, "tolerances", "metric = absolute tolerance")
    suffixed = tuple(f"{m}_{p}" for m in METRICS for p in PIXEL_SETS if p != DEFAULT_PIXEL_SET)
    for key, v in tol.items():
        if key not in METRICS + suffixed + ("mean_lod", "texels_per_pixel"):
            _fail(source, f"tolerances.{key}", f"is not a metric{suggest(key, METRICS)}")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not v >= 0 or not math.isfinite(v):
            _fail(source, f"tolerances.{key}", f"must be a finite number >= 0, got {v!r}")
    return Study(name, scene, axes, tuple(filters), tuple(compute), frames, reps, {k: float(v) for k, v in tol.items()},
                 bool(met.get("save_frames", False)), sets, textures, digests, plugins)


def load_study(path) -> Study:
    from aliasing.scene import read_toml_text

    p = Path(path)
    text = read_toml_text(p, "study", "a .toml study (see studies/)", StudyError)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise StudyError(f"{p}: malformed TOML: {e}; check the quoting and brackets there") from None
    return parse_study(data, source=str(p), name=p.stem, base=p.parent)
