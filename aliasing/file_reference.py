"""The scene-file and study-file reference: every section and key, with its TOML type, default,
allowed values and one line of meaning, in one declarative table (`SCENE`, `STUDY`).

The parsers stay hand-written (`aliasing.scene`, `aliasing.study.spec`): their one-line,
did-you-mean, field-path messages are pinned by hundreds of hostile-input tests, and pydantic's are multi-line
without a did-you-mean and cost start-up time (docs/benchmarks-log.md, "The file parsers"). They take their key sets (and the study's defaults) from this table, and
``tests/test_file_reference.py`` checks every key's default, type, range and choices against them.

``python -m aliasing.file_reference`` prints ``docs/file-reference.md``;
``python -m aliasing.file_reference --json-schema scene|study`` prints a JSON Schema (draft
2020-12) of that file kind for editors (Taplo, Even Better TOML).

Imports nothing heavy at module level (scene.py and spec.py import it): the filter options and
the parsers' collections of allowed values are looked up when rendered.
"""

from __future__ import annotations

import importlib
import json
import math
import re
import sys
from dataclasses import dataclass

from aliasing import limits

__all__ = ["Key", "Section", "Computed", "REQUIRED", "SCENE", "STUDY", "SCENE_EXAMPLE", "STUDY_EXAMPLE", "key_names",
           "key_variants", "key_defaults", "rows", "markdown", "json_schema", "main"]


@dataclass(frozen=True)
class Computed:
    """A default the parser works out rather than a value: ``text`` says what it is; ``value``
    ("module:function", called without arguments) returns it as it can be written in a file, if
    it can."""

    text: str
    value: str = ""


#: The default of a key that must be given.
REQUIRED = Computed("required")


@dataclass(frozen=True)
class Key:
    """One key: its ``name`` in its table, ``type`` (see `TYPES_DOC`), ``default`` (the value the
    parser uses when the key is absent, as written in TOML, or a `Computed`), ``doc`` (one line),
    the inclusive range [``low``, ``high``] of its numbers (``*_open``: exclusive; None:
    unbounded), ``choices`` (the allowed strings, or "module:NAME" of the parser's own
    collection), ``allowed`` (the allowed values in words, where range and choices do not say it)
    and ``same_as`` ("scene:PATH": the table has the keys of that section of the other file kind)."""

    name: str
    type: str
    default: object = REQUIRED
    doc: str = ""
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple | str = ()
    allowed: str = ""
    same_as: str = ""


@dataclass(frozen=True)
class Section:
    """The keys of one table, in the parser's order (its messages list them so): ``path`` ("" the
    top level, "camera", "textures.NAME", "objects[]"); ``keys``, or "module:function" returning
    them (the filter options); ``variant``: the value of the table's ``selector`` key this list
    is for; ``open``: keys beyond these are the filter's own (checked by it, not here)."""

    path: str
    keys: tuple | str
    variant: str = ""
    selector: str = ""
    open: bool = False


TYPES_DOC = (
    "Types: `string`, `integer`, `float` (an integer is accepted), `boolean`, `table`; `T[n]` is an array of n T, "
    "`T[]` an array of any length, `table[]` an array of tables (`[[objects]]`), `(A or B)[]` an array of either, "
    "`geometric` the table `{ geometric = [start, stop, count] }` (count values spaced geometrically); `A or B` "
    "either; `any` anything."
)


def _num(v) -> str:
    if isinstance(v, float) and v.is_integer() and abs(v) < 1e5:
        v = int(v)
    return re.sub(r"e\+?(-?)0*(\d)", r"e\1\2", f"{v:g}") if isinstance(v, float) else str(v)


_M, _L, _C, _UV = limits.MAX_COORD, limits.MIN_LENGTH, limits.MAX_COLOUR, limits.MAX_UV

# -- scene files (aliasing.scene) ---------------------------------------------------------------
_KIND = Key("kind", "string", "checker", "what the texture is: the analytic checkerboard, an image file or a scikit-image photograph")
_WRAP = Key("wrap", "string", "repeat", "how uv outside [0, 1] is read", choices="aliasing.texture.wrap:WRAP_MODES")
_BORDER = Key("border", "float[]", Computed("0 in every channel"), "the linear-light colour outside the texture for wrap = \"border\", "
              "one number per channel", low=-_C, high=_C)
_ENC = "aliasing.texture.colour_space:ENCODINGS"

_TYPE = Key("type", "string", REQUIRED, "the kind of object; sets which of the keys below it takes")
_TEXTURE = Key("texture", "string", Computed("the scene's only texture (required when it has several)"),
               "the name of the texture it carries (a textures.NAME)")
_SUBDIV = Key("subdivisions", "integer", 1, "n x n quads (2 n^2 triangles)", 1, limits.MAX_SUBDIVISIONS)
_WIDTH = Key("width", "float", 1.0, "side along local x (world units), in the plane z = 0 centred at the origin", _L, _M)
_HEIGHT = Key("height", "float", 1.0, "side along local y (world units)", _L, _M)
_UV0 = Key("uv0", "float[2]", [0.0, 0.0], "texture coordinates (u, v) of the corner at (-width/2, -height/2)", -_UV, _UV)
_UV1 = Key("uv1", "float[2]", [1.0, 1.0], "texture coordinates (u, v) of the corner at (width/2, height/2)", -_UV, _UV)
_RADIUS = Key("radius", "float", 1.0, "radius (world units), centred at the origin", _L, _M)
_PROXY = (
    Key("proxy", "string", Computed("none: the mesh's own uv"), "carry the texture coordinates from this proxy shape "
        "(centred at the origin, axis along y)", choices="aliasing.geometry.mappings:PROXIES"),
    Key("method", "string", "centre", "how a vertex finds its proxy point (with proxy)", choices="aliasing.geometry.mappings:PROXY_METHODS"),
    Key("proxy_radius", "float", 1.0, "the proxy's radius, half the side for the cube (with proxy)", _L, _M),
    Key("proxy_height", "float", 2.0, "the cylinder proxy's height (with proxy)", _L, _M),
    Key("proxy_translate", "float[3]", [0.0, 0.0, 0.0], "moves the proxy, in the mesh's own coordinates (with proxy)", -_M, _M),
)
_PLACEMENT = (
    Key("translate", "float[3]", [0.0, 0.0, 0.0], "moves the object (world units), after rotate", -_M, _M),
    Key("rotate", "float[3]", [0.0, 0.0, 0.0], "rotation in degrees about the world x, y, z axes (x first)", -_M, _M),
)

SCENE = (
    Section("", (
        Key("plugins", "string[]", [], "plug-in files (relative to this file) or modules, loaded first: they register filters"),
        Key("camera", "table", {}, "the camera"),
        Key("texture", "table", Computed("none"), "the scene's one texture, named default (the keys of textures.NAME); "
            "not with textures", same_as="scene:textures.NAME"),
        Key("textures", "table", {"default": {}}, "the textures by name, each a textures.NAME table"),
        Key("objects", "table[]", REQUIRED, f"the objects, at least one: [[objects]] tables; at most "
            f"{limits.MAX_TRIANGLES:,} triangles in all"),
        Key("render", "table", {}, "how the scene is shaded"),
    )),
    Section("camera", (
        Key("position", "float[3]", [0.0, 0.0, 0.0], "the eye (world units); camera space looks down +z, x right, y up", -_M, _M),
        Key("target", "float[3]", [0.0, 0.0, 1.0], "the point looked at", -_M, _M),
        Key("up", "float[3]", [0.0, 1.0, 0.0], "the world's up direction (not parallel to the view direction)", -_M, _M),
        Key("fov_y", "float", 60.0, "vertical field of view in degrees (perspective)", 0, 180, True, True),
        Key("resolution", "integer[2] or integer", [512, 512], "[width, height] in pixels; one integer for a square image",
            1, limits.MAX_RESOLUTION),
        Key("near", "float", 0.01, "near clipping distance, below far", 0, _M, True),
        Key("far", "float", 1000.0, f"far clipping distance; far / near at most {_num(limits.MAX_FAR_NEAR)}", 0, _M * 1e3, True),
        Key("projection", "string", "perspective", "the projection", choices="aliasing.camera:PROJECTIONS"),
        Key("ortho_height", "float", 2.0, "height of the view in world units (orthographic)", _L, _M),
    )),
    Section("textures.NAME", (
        _KIND,
        Key("size", "integer or integer[2]", 256, "texels per side, or [width, height]", 1, limits.MAX_CHECKER_SIDE),
        Key("checks", "integer or integer[2]", 8, "checks per side of the texture, or [along u, along v]", 1, limits.MAX_CHECKS),
        Key("colors", "float[3][]", [[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]], "the two colours [[r, g, b], [r, g, b]] of the checks, "
            "in the encoding", -_C, _C),
        Key("encoding", "string", "linear", "how the colours are encoded", choices=_ENC),
        _WRAP, _BORDER,
    ), variant="checker", selector="kind"),
    Section("textures.NAME", (
        _KIND,
        Key("path", "string", REQUIRED, "the image file (PNG, EXR, TIFF, ...; relative to this file)"),
        Key("encoding", "string", Computed("the file's own"), "overrides the encoding the file declares", choices=_ENC),
        _WRAP, _BORDER,
    ), variant="file", selector="kind"),
    Section("textures.NAME", (
        _KIND,
        Key("image", "string", REQUIRED, "one of scikit-image's bundled photographs", choices="aliasing.texture:BUNDLED_IMAGES"),
        Key("encoding", "string", "srgb", "how its texels are read", choices=_ENC),
        _WRAP, _BORDER,
    ), variant="skimage", selector="kind"),
    Section("objects[]", (
        _TYPE, _TEXTURE,
        Key("size", "float", 1.0, "side length of the square plane (world units)", _L, _M),
        Key("repeats", "float", 1.0, "texture repeats across a side: (u, v) spans [0, repeats]", 0, limits.MAX_REPEATS, True),
        Key("distance", "float", 2.0, "eye to the plane's centre, which lies on the view axis", _L, _M),
        Key("obliquity", "float", 0.0, "degrees between the plane's normal and the direction to the eye: 0 faces the camera", 0, 90),
        Key("rotation", "float", 0.0, "in-plane rotation of the texture about the plane's centre (degrees)", -_M, _M),
        _SUBDIV,
    ), variant="checker_plane", selector="type"),
    Section("objects[]", (_TYPE, _TEXTURE, _SUBDIV, _WIDTH, _HEIGHT, _UV0, _UV1) + _PLACEMENT, variant="grid", selector="type"),
    Section("objects[]", (_TYPE, _TEXTURE, _WIDTH, _HEIGHT, _UV0, _UV1) + _PLACEMENT, variant="plane", selector="type"),
    Section("objects[]", (
        _TYPE, _TEXTURE,
        Key("positions", "float[3][]", REQUIRED, "vertex positions [[x, y, z], ...]", -_M, _M),
        Key("uvs", "float[2][]", Computed("required unless proxy is given"), "vertex texture coordinates [[u, v], ...]", -_UV, _UV),
        Key("triangles", "integer[3][]", REQUIRED, "vertex indices [[i, j, k], ...] from 0"),
    ) + _PROXY + _PLACEMENT, variant="mesh", selector="type"),
    Section("objects[]", (
        _TYPE, _TEXTURE,
        Key("n_around", "integer", 64, "segments around the axis", 3, limits.MAX_SEGMENTS),
        Key("n_height", "integer", 8, "segments along the axis", 1, limits.MAX_SEGMENTS),
        _RADIUS,
        Key("height", "float", 2.0, "height along y from 0 (the side only, no caps)", _L, _M),
    ) + _PLACEMENT, variant="cylinder", selector="type"),
    Section("objects[]", (
        _TYPE, _TEXTURE,
        Key("n_lon", "integer", 64, "segments of longitude", 3, limits.MAX_SEGMENTS),
        Key("n_lat", "integer", 32, "segments of latitude", 2, limits.MAX_SEGMENTS),
        _RADIUS,
    ) + _PLACEMENT, variant="sphere", selector="type"),
    Section("objects[]", (
        _TYPE, _TEXTURE,
        Key("subdivisions", "integer", 8, "n x n quads per face", 1, limits.MAX_SEGMENTS),
        Key("size", "float", 2.0, "side length of the cube, centred at the origin (world units)", _L, _M),
    ) + _PLACEMENT, variant="cube", selector="type"),
    Section("objects[]", (
        _TYPE, _TEXTURE,
        Key("path", "string", REQUIRED, "an OBJ, PLY or STL mesh file (relative to this file); without a proxy, an OBJ whose faces all have vt"),
    ) + _PROXY + _PLACEMENT, variant="file", selector="type"),
    Section("render", (
        Key("filter", "string", Computed("", "aliasing.file_reference:default_filter"), "the method that shades the textures",
            allowed="a filter, reference or a peer (gl:trilinear, ...): `aliasing plan --filter NAME`"),
        Key("interpolation", "string", "perspective", "how uv is interpolated across triangles",
            choices="aliasing.raster:INTERPOLATIONS"),
        Key("background", "float[3]", [0.18, 0.18, 0.18], "linear RGB of the pixels no object covers", -_C, _C),
        Key("options", "table", {}, "the filter's options (below; the ones it does not honour stay at their defaults)"),
    )),
    Section("render.options", "aliasing.file_reference:scene_option_keys", open=True),
)

# -- study files (aliasing.study.spec) ----------------------------------------------------------
_AXIS_NUMBERS = f"at most {limits.MAX_STUDY_AXIS} values"

STUDY = (
    Section("", (
        Key("plugins", "string[]", [], "plug-in files (relative to this file) or modules, loaded first: they register filters"),
        Key("scene", "table", {}, "the scene, fixed for the whole study: a checker plane in front of the camera"),
        Key("axes", "table", {}, "the swept parameters: every combination is a scenario"),
        Key("filters", "(table or string)[]", Computed("every filter (the package's and its plug-ins'), not the reference "
            "nor the peers", "aliasing.file_reference:default_filters"), "the methods each scenario renders: [[filters]] tables, "
            "or names"),
        Key("metrics", "table", {}, "what is measured against the reference"),
        Key("tolerances", "table", {}, "for `aliasing check`: the absolute tolerance of each metric"),
        Key("textures", "table", {}, "fixed textures by name, for axes.texture"),
    )),
    Section("scene", (
        Key("fov_y", "float", 60.0, "the camera's vertical field of view (degrees)", 0, 180, True, True),
        Key("plane_size", "float", 40.0, "side of the checker plane (world units)", _L, _M),
        Key("repeats", "float", 20.0, "texture repeats across a side of the plane", 0, limits.MAX_REPEATS, True),
    )),
    Section("axes", (
        Key("distance", "float[] or geometric", [4.0], f"eye to the plane's centre (world units); {_AXIS_NUMBERS}", _L, _M),
        Key("obliquity", "float[] or geometric", [60.0], "degrees between the plane's normal and the direction to the eye", 0, 90),
        Key("rotation", "float[] or geometric", [0.0], "in-plane rotation of the texture (degrees)", -360000, 360000),
        Key("texture_size", "integer[] or geometric", [256], "the checker's texels per side", 1, limits.MAX_STUDY_RESOLUTION),
        Key("checks", "integer[] or geometric", [16], "the checker's checks per side", 1, limits.MAX_CHECKS),
        Key("resolution", "integer[] or geometric", [128], "image pixels per side (square)", 1, limits.MAX_STUDY_RESOLUTION),
        Key("subdivisions", "integer[] or geometric", [1], "the plane's quads per side", 1, limits.MAX_STUDY_SUBDIVISIONS),
        Key("interpolation", "string[]", ["perspective"], "how uv is interpolated across triangles",
            choices="aliasing.raster:INTERPOLATIONS"),
        Key("texture", "string[]", ["checker"], "textures: a fixed one does not cross texture_size and checks (its rows carry 0)",
            allowed="checker (the analytic checkerboard of texture_size and checks), a bundled image (brick, grass, gravel, "
                    "text, astronaut; sRGB) or a textures.NAME"),
    )),
    Section("filters[]", (
        Key("name", "string", REQUIRED, "the method", allowed="a filter, reference or a peer (gl:aniso16, oiio:trilinear, "
            "mitsuba:spp64): `aliasing plan --filter NAME`"),
        Key("options", "table", {}, "its options (below); a list value sweeps that option, one entry per combination"),
        Key("label", "string", "", "the results' filter column; \"\": the name, with the options that differ from the "
            "defaults (aniso[max_aniso=4])"),
    )),
    Section("filters[].options", "aliasing.file_reference:study_option_keys", open=True),
    Section("metrics", (
        Key("compute", "string[]", Computed("", "aliasing.file_reference:default_metrics"), "the metrics each cell computes",
            choices="aliasing.metrics:METRICS"),
        Key("flicker_frames", "integer", 4, "sub-pixel shifted frames of the flicker metric", 2, 64),
        Key("repeats", "integer", 3, "timing: the best of this many renders", 1, 100),
        Key("save_frames", "boolean", False, "also write each cell's frame to RESULTS_DIR/frames/KEY.png"),
        Key("pixel_sets", "string[]", ["interior"], "the pixel sets the metrics count; the others add suffixed columns "
            "(rmse_edges)", choices="aliasing.pixel_sets:PIXEL_SETS"),
    )),
    Section("tolerances", (
        Key("METRIC", "float", Computed("the metric's registry tolerance (Metric.tolerance)"), "absolute tolerance of that "
            "column for `aliasing check`; METRIC: a metric, a suffixed column (rmse_edges), mean_lod or texels_per_pixel", 0),
    )),
    Section("textures", (
        Key("NAME", "table", Computed("none"), "a fixed texture: a scene file's textures.NAME table (paths relative to this "
            "file); not named checker", same_as="scene:textures.NAME"),
    )),
)

FILES = {"scene": SCENE, "study": STUDY}

SCENE_EXAMPLE = """\
[camera]
position = [0.0, 0.0, 0.0]
target = [0.0, 0.0, 1.0]
fov_y = 60.0
resolution = [512, 512]

[textures.checker]
kind = "checker"
size = 512        # texels per side
checks = 8        # checks per side of the texture

[[objects]]
type = "checker_plane"
texture = "checker"
size = 40.0       # world units per side
repeats = 20      # the texture tiles 20 x 20 times across the plane
distance = 4.0    # eye to plane centre, along the view axis
obliquity = 75.0  # degrees between the plane normal and the direction to the eye

[render]
filter = "bilinear"
interpolation = "perspective"
"""

STUDY_EXAMPLE = """\
[scene]
fov_y = 60
plane_size = 40
repeats = 20

[axes]
distance = [4]            # or { geometric = [start, stop, count] }
obliquity = [0, 75]
texture_size = [128]
checks = [16]
resolution = [48]

[[filters]]
name = "trilinear"
[[filters]]
name = "aniso"
label = "aniso 4x"
options = { max_aniso = 4 }

[metrics]
compute = ["aliasing_error", "moire", "blur", "rmse", "psnr", "ssim"]
repeats = 1

[tolerances]              # for `aliasing check`: absolute, per metric
rmse = 1e-9
"""


# -- lookups for the parsers -------------------------------------------------------------------
def _resolve(ref: str):
    module, _, name = ref.partition(":")
    return getattr(importlib.import_module(module), name)


def section_keys(section: Section) -> tuple:
    """The section's keys (the filter options' looked up)."""
    return section.keys if isinstance(section.keys, tuple) else tuple(_resolve(section.keys)())


def _sections(kind: str, path: str) -> list:
    found = [s for s in FILES[kind] if s.path == path]
    if not found:
        raise KeyError(f"the {kind} file reference has no section {path!r}")
    return found


def key_names(kind: str, path: str, variant: str = "") -> tuple:
    """The names of the keys of ``kind``'s ("scene", "study") section ``path`` (of ``variant``), in order."""
    for s in _sections(kind, path):
        if s.variant == variant:
            return tuple(k.name for k in section_keys(s))
    raise KeyError(f"the {kind} file reference has no variant {variant!r} of {path!r}")


def key_variants(kind: str, path: str) -> dict:
    """{variant: key names} of a section given per variant, in the table's order."""
    return {s.variant: tuple(k.name for k in section_keys(s)) for s in _sections(kind, path)}


def key_defaults(kind: str, path: str) -> dict:
    """{name: default} of the section's keys whose default is a value (fresh copies: the caller may change them)."""
    (s,) = _sections(kind, path)
    return {k.name: json.loads(json.dumps(k.default)) for k in section_keys(s) if not isinstance(k.default, Computed)}


# -- the lazily looked-up parts ----------------------------------------------------------------
_OPTION_TYPES = {bool: "boolean", int: "integer", float: "float", str: "string"}


def _option_keys(sweep: bool) -> list:
    from aliasing.filters.options import SHARED_OPTIONS

    out = []
    for o in SHARED_OPTIONS:
        t = _OPTION_TYPES[o.type]
        unbounded = o.type is float and o.low is None and o.high is None
        out.append(Key(o.name, f"{t} or {t}[]" if sweep else t, o.default, o.doc, o.low, o.high, choices=o.choices or (),
                       allowed=("any number" if o.finite else "any number, infinities allowed") if unbounded else ""))
    out.append(Key("NAME", "any", Computed("the filter's"), "a filter's own options: `aliasing plan --filter NAME` lists "
                   "them, with type, default and meaning"))
    return out


def scene_option_keys() -> list:
    """The shared filter options (`aliasing.filters.options.SHARED_OPTIONS`) as render.options keys."""
    return _option_keys(False)


def study_option_keys() -> list:
    """The shared filter options as filters[].options keys (a list sweeps)."""
    return _option_keys(True)


def default_filter() -> str:
    """The filter a scene uses when it names none (`aliasing.filters.DEFAULT_FILTER`)."""
    from aliasing.filters import DEFAULT_FILTER

    return DEFAULT_FILTER


def default_filters() -> list:
    """The [[filters]] a study without any gets: every filter, not the reference nor the peers."""
    from aliasing.methods import method_names

    return [{"name": m} for m in method_names(peers=False) if m != "reference"]


def default_metrics() -> list:
    """The metrics a study computes without metrics.compute: those the registry marks default."""
    from aliasing.metrics import METRICS

    return [name for name, m in METRICS.items() if m.default]


def choices(key: Key, section: Section | None = None, kind: str = "") -> tuple:
    """The strings ``key`` allows (a variant selector: its section's variants), () where it is not a choice."""
    if section is not None and section.selector == key.name:
        return tuple(key_variants(kind, section.path))
    return tuple(_resolve(key.choices)) if isinstance(key.choices, str) else tuple(key.choices)


# -- the Markdown page ---------------------------------------------------------------------------
def toml_value(v) -> str:
    """``v`` as a TOML literal (numbers with nan and inf, strings, booleans, lists, inline tables;
    a key that is not bare is quoted)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{toml_key(k)} = {toml_value(x)}" for k, x in v.items()) + " }" if v else "{}"
    raise TypeError(f"no TOML literal for {v!r}")


def toml_key(k) -> str:
    """A TOML key: bare where TOML allows it, else quoted."""
    k = str(k)
    return k if k and all(c.isascii() and (c.isalnum() or c in "_-") for c in k) else json.dumps(k)


def _range(key: Key) -> str:
    lo, hi = key.low, key.high
    if lo is not None and hi is not None:
        if lo == -hi and not key.low_open and not key.high_open:
            return f"within +-{_num(hi)}"
        return f"{'(' if key.low_open else '['}{_num(lo)}, {_num(hi)}{')' if key.high_open else ']'}"
    if lo is not None:
        return f"{'>' if key.low_open else '>='} {_num(lo)}"
    if hi is not None:
        return f"{'<' if key.high_open else '<='} {_num(hi)}"
    return ""


def allowed_text(key: Key, section: Section | None = None, kind: str = "") -> str:
    """What ``key`` allows, in words: its choices, range or ``allowed``."""
    if key.allowed:
        return key.allowed
    c = choices(key, section, kind)
    if c:
        return ", ".join(map(str, c))
    return _range(key)


def default_text(key: Key) -> str:
    d = key.default
    if not isinstance(d, Computed):
        return f"`{toml_value(d)}`"
    if d.text:
        return d.text
    return f"`{toml_value(_resolve(d.value)())}`"


def _path(section_path: str, name: str) -> str:
    return f"{section_path}.{name}" if section_path else name


def rows(kind: str) -> list:
    """[(path, key, variants, section)] of ``kind``'s every key, in order; ``variants``: those of
    its section that take it (() where all do or the section has none). A key shared by
    variants is listed once."""
    out = []
    sections = FILES[kind]
    for path in dict.fromkeys(s.path for s in sections):
        group = [s for s in sections if s.path == path]
        listed = []
        for s in group:
            for k in section_keys(s):
                if any(k == j for j in listed):
                    continue
                listed.append(k)
                takers = tuple(g.variant for g in group if any(k == j for j in section_keys(g)))
                out.append((_path(path, k.name), k, takers if len(takers) < len(group) else (), s))
    return out


def _variants_text(section: Section, takers: tuple, kind: str) -> str:
    if not takers:
        return ""
    every = tuple(key_variants(kind, section.path))
    rest = [v for v in every if v not in takers]
    said = f"all but {', '.join(rest)}" if len(rest) < len(takers) else ", ".join(takers)
    return f" ({section.selector} {said})"


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _table(kind: str) -> list:
    lines = ["| Key | Type | Default | Allowed | Meaning |", "|---|---|---|---|---|"]
    for path, key, takers, section in rows(kind):
        meaning = key.doc
        other, _, other_path = key.same_as.partition(":")
        if other and other != kind:
            meaning += f" (see {other} files: {other_path})"
        lines.append("| " + " | ".join(_cell(c) for c in (
            f"`{path}`{_variants_text(section, takers, kind)}", f"`{key.type}`", default_text(key),
            allowed_text(key, section, kind), meaning)) + " |")
    return lines


def markdown() -> str:
    """The reference page: docs/file-reference.md."""
    out = [
        "# Scene and study file reference",
        "",
        "<!-- Generated by `python -m aliasing.file_reference > docs/file-reference.md` from the table in "
        "aliasing/file_reference.py; edit that, not this page. -->",
        "",
        "Every key of both file kinds, with its type, default, allowed values and meaning. The parsers "
        "(`aliasing/scene.py`, `aliasing/study/spec.py`) stay hand-written for their one-line, did-you-mean, field-path "
        "messages (pydantic's are multi-line, without a did-you-mean, and cost start-up time: docs/benchmarks-log.md) "
        "and take their keys from one declarative table, `aliasing/file_reference.py`, which generates this page; "
        "`tests/test_file_reference.py` checks every key's default, type, range and choices against the parsers, so "
        "the page cannot drift from them.",
        "",
        TYPES_DOC + " Paths: `NAME` (and `METRIC`) is a name the file chooses, `[]` each entry of an array of tables; "
        "`(type cube)` or `(kind file)` says which object types or texture kinds take a key, where not all do. "
        "`python -m aliasing.file_reference --json-schema scene` (or `study`) prints a JSON Schema for editors.",
        "",
        "## Scene files",
        "",
        "`aliasing render SCENE.toml`, `aliasing plan SCENE.toml` (parsed by `aliasing.scene`), e.g. "
        "`studies/oblique_plane.toml`:",
        "",
        "```toml",
        SCENE_EXAMPLE.rstrip("\n"),
        "```",
        "",
        *_table("scene"),
        "",
        "## Study files",
        "",
        "`aliasing study STUDY.toml -o RESULTS_DIR` (parsed by `aliasing.study.spec`), e.g. `studies/ci_small.toml`:",
        "",
        "```toml",
        STUDY_EXAMPLE.rstrip("\n"),
        "```",
        "",
        *_table("study"),
        "",
    ]
    return "\n".join(out)


# -- JSON Schema ---------------------------------------------------------------------------------
def _scalar_schema(base: str, key: Key, child) -> dict:
    if base in ("float", "integer"):
        s = {"type": "number" if base == "float" else "integer"}
        if key.low is not None:
            s["exclusiveMinimum" if key.low_open else "minimum"] = key.low
        if key.high is not None:
            s["exclusiveMaximum" if key.high_open else "maximum"] = key.high
        return s
    if base == "string":
        return {"type": "string"}
    if base == "boolean":
        return {"type": "boolean"}
    if base == "table":
        return child()
    if base == "geometric":
        return {"type": "object", "properties": {"geometric": {"type": "array", "items": {"type": "number"}, "minItems": 3,
                                                              "maxItems": 3}}, "required": ["geometric"], "additionalProperties": False}
    if base == "any":
        return {}
    raise ValueError(f"unknown type {base!r} of key {key.name!r}")


def _type_schema(kind: str, path: str, key: Key, section: Section | None, types: str = "") -> dict:
    """The schema of ``key``'s type (or of ``types``, a part of it) at ``path``."""
    alts = []
    for alt in re.split(r" or (?![^(]*\))", types or key.type):
        m = re.fullmatch(r"(\w+|\(.+\))((?:\[\d*\])*)", alt.strip())
        if m is None:
            raise ValueError(f"unknown type {alt!r} of key {key.name!r}")
        dims = re.findall(r"\[(\d*)\]", m.group(2))
        if m.group(1).startswith("("):  # (A or B)[]: an array of either
            s = _type_schema(kind, path + "[]", key, section, m.group(1)[1:-1])
            for d in reversed(dims):
                s = {"type": "array", "items": s, **({"minItems": int(d), "maxItems": int(d)} if d else {})}
            alts.append(s)
            continue
        child_path = path + "[]" if m.group(1) == "table" and dims else path

        def child(p=child_path):
            if key.same_as:
                other, _, sp = key.same_as.partition(":")
                return _object_schema(other, sp)
            return _object_schema(kind, p) if _has(kind, p) else _map_schema(kind, p + ".NAME")

        s = _scalar_schema(m.group(1), key, child)
        c = choices(key, section, kind)
        if c and m.group(1) == "string":
            s["enum"] = list(c)
        for d in reversed(dims):
            s = {"type": "array", "items": s, **({"minItems": int(d), "maxItems": int(d)} if d else {})}
        alts.append(s)
    return alts[0] if len(alts) == 1 else {"anyOf": alts}


def _has(kind: str, path: str) -> bool:
    return any(s.path == path for s in FILES[kind])


def _map_schema(kind: str, path: str) -> dict:
    return {"type": "object", "additionalProperties": _object_schema(kind, path) if _has(kind, path) else {"type": "object"}}


def _properties(kind: str, section: Section) -> tuple:
    props, extra, required = {}, None, []
    for k in section_keys(section):
        s = _type_schema(kind, _path(section.path, k.name), k, section)
        if k.doc:
            s["description"] = k.doc
        if not isinstance(k.default, Computed):
            s["default"] = k.default
        if k.name.isupper():
            extra = s
            continue
        props[k.name] = s
        if k.default is REQUIRED:
            required.append(k.name)
    return props, extra, required


def _object_schema(kind: str, path: str) -> dict:
    group = _sections(kind, path)
    if len(group) == 1 and not group[0].variant:
        props, extra, required = _properties(kind, group[0])
        s = {"type": "object", "properties": props}
        s["additionalProperties"] = extra if extra is not None else bool(group[0].open)
        if required:
            s["required"] = required
        return s
    selector = group[0].selector
    sel_key = next(k for k in section_keys(group[0]) if k.name == selector)
    out = {"type": "object", "properties": {selector: {"enum": [g.variant for g in group]}}, "allOf": []}
    if sel_key.default is REQUIRED:
        out["required"] = [selector]
    for g in group:
        props, _, required = _properties(kind, g)
        when = {"properties": {selector: {"const": g.variant}}, "required": [selector]}
        if sel_key.default == g.variant:
            when = {"anyOf": [when, {"not": {"required": [selector]}}]}
        then = {"properties": props, "additionalProperties": False}
        if required:
            then["required"] = required
        out["allOf"].append({"if": when, "then": then})
    return out


def json_schema(kind: str) -> dict:
    """A JSON Schema (draft 2020-12) of ``kind``'s files ("scene" or "study"), from the table."""
    s = _object_schema(kind, "")
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": f"aliasing {kind} file",
            "description": "generated by python -m aliasing.file_reference --json-schema " + kind, **s}


def main(argv=None) -> int:
    """``python -m aliasing.file_reference``: the Markdown page; ``--json-schema scene|study``: that schema."""
    args = list(sys.argv[1:] if argv is None else argv)
    if not args:
        sys.stdout.write(markdown())
        return 0
    if len(args) == 2 and args[0] == "--json-schema" and args[1] in FILES:
        sys.stdout.write(json.dumps(json_schema(args[1]), indent=2) + "\n")
        return 0
    sys.stderr.write("usage: python -m aliasing.file_reference [--json-schema scene|study]\n")
    return 2


if __name__ == "__main__":  # the package's own module, whose Key and Computed the lazily looked-up keys are
    from aliasing.file_reference import main as _main

    sys.exit(_main())
