"""The file reference (`aliasing.file_reference`) against the parsers it documents: the committed
page is the generated one, every key is accepted with its documented default (the parser's own),
a value of the wrong type or out of the documented range or choices is refused naming the key,
an unknown key gets a did-you-mean, and the JSON Schema accepts the shipped files."""

from __future__ import annotations

import copy
import dataclasses
import json
import tempfile
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from aliasing import file_reference as fr
from aliasing.errors import SceneError, StudyError
from aliasing.scene import OBJECT_TYPES, _OBJ_KEYS, parse_scene, parse_texture
from aliasing.study.spec import parse_study

ROOT = Path(__file__).resolve().parents[1]
STUDIES = ROOT / "studies"
PNG = STUDIES / "textures" / "uv_grid.png"
#: an OBJ with texture coordinates (a file object without a proxy needs them), written once for these tests
QUAD_OBJ = Path(tempfile.mkdtemp(prefix="aliasing-file-reference-")) / "quad.obj"
QUAD_OBJ.write_text("v -1 -1 4\nv 1 -1 4\nv 1 1 4\nv -1 1 4\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\n")
ABSENT = object()

TEXTURE_BASE = {"checker": {"kind": "checker", "size": 16, "checks": 4}, "file": {"kind": "file", "path": str(PNG)},
                "skimage": {"kind": "skimage", "image": "brick"}}
MESH = {"positions": [[-1, -1, 5], [1, -1, 5], [0, 1, 5]], "uvs": [[0, 0], [1, 0], [0.5, 1]], "triangles": [[0, 1, 2]]}
OBJECT_BASE = {"mesh": MESH, "file": {"path": str(QUAD_OBJ)}}
NEEDS_PROXY = ("method", "proxy_radius", "proxy_height", "proxy_translate")
#: a valid value of each key whose default cannot be written down (required, or worked out by the parser)
SAMPLES = {
    ("scene", "texture"): {"kind": "checker", "size": 16},
    ("scene", "objects"): [{"type": "checker_plane"}],
    ("scene", "textures.NAME.path"): str(PNG),
    ("scene", "textures.NAME.encoding"): "srgb",
    ("scene", "textures.NAME.image"): "grass",
    ("scene", "objects[].texture"): "default",
    ("scene", "objects[].positions"): MESH["positions"],
    ("scene", "objects[].uvs"): MESH["uvs"],
    ("scene", "objects[].triangles"): MESH["triangles"],
    ("scene", "objects[].proxy"): "sphere",
    ("scene", "objects[].path"): str(QUAD_OBJ),
    ("study", "filters[].name"): "trilinear",
    ("study", "tolerances.METRIC"): 1e-9,
    ("study", "textures.NAME"): {"kind": "skimage", "image": "brick"},
}
#: the path a message names where it is not the key's own: the parser names the table ``texture`` becomes
MESSAGE_PATH = {("scene", "texture"): "textures.default"}


def _cases():
    out = []
    for kind, sections in fr.FILES.items():
        for s in sections:
            for k in fr.section_keys(s):
                if s.open and k.name.isupper():
                    continue  # a filter's own options: the filter's descriptor checks them
                out.append(pytest.param(kind, s, k, id=f"{kind}:{s.path}{'[' + s.variant + ']' if s.variant else ''}.{k.name}"))
    return out


CASES = _cases()


def _scene(section, key, value=ABSENT):
    """(data, path): the smallest valid scene with ``key`` of ``section`` set to ``value``
    (ABSENT: not set), and the key's path as messages name it."""
    data = {"objects": [{"type": "checker_plane"}]}
    p = section.path
    if p == "":
        put, where = data, key.name
    elif p == "camera":
        put, where = data.setdefault("camera", {}), f"camera.{key.name}"
    elif p == "textures.NAME":
        put = data.setdefault("textures", {})["t"] = {k: v for k, v in TEXTURE_BASE[section.variant].items() if k != key.name}
        where = f"textures.t.{key.name}"
    elif p == "objects[]":
        put = {"type": section.variant, **copy.deepcopy(OBJECT_BASE.get(section.variant, {}))}
        if key.name in NEEDS_PROXY:
            put["proxy"] = "cylinder"
        data["objects"], where = [put], f"objects[0].{key.name}"
    elif p == "render":
        put, where = data.setdefault("render", {}), f"render.{key.name}"
    elif p == "render.options":
        data["render"] = {"filter": "reference", "options": {}}  # the reference takes every shared option
        put, where = data["render"]["options"], f"render.options.{key.name}"
    else:
        raise AssertionError(f"no scene case for section {p!r}: add one")
    if value is not ABSENT:
        put[key.name] = copy.deepcopy(value)
    return data, where


def _study(section, key, value=ABSENT):
    """`_scene` for a study: (data, path)."""
    data = {"filters": ["bilinear"]}
    p = section.path
    name = {"METRIC": "rmse", "NAME": "mine"}.get(key.name, key.name)
    if p == "":
        if key.name == "filters":
            data = {}
        put, where = data, name
    elif p in ("scene", "axes", "metrics", "tolerances", "textures"):
        put, where = data.setdefault(p, {}), f"{p}.{name}"
    elif p == "filters[]":
        put = {"name": "bilinear"}
        data["filters"], where = [put], f"filters[0].{name}"
    elif p == "filters[].options":
        put = {}
        data["filters"], where = [{"name": "reference", "options": put}, "bilinear"], f"filters[0].options.{name}"
    else:
        raise AssertionError(f"no study case for section {p!r}: add one")
    if value is not ABSENT:
        put[name] = copy.deepcopy(value)
    return data, where


def _parse(kind, data, tmp_path):
    if kind == "scene":
        return parse_scene(data, source="s.toml", base=tmp_path)
    return parse_study(data, source="s.toml", base=tmp_path)


def _build(kind, section, key, value=ABSENT):
    return (_scene if kind == "scene" else _study)(section, key, value)


def _canon(x):
    """A comparable form of a parsed scene or study (arrays by their bytes; a scene object's
    description, the table as written, left out)."""
    if isinstance(x, np.ndarray):
        return ("array", x.shape, x.dtype.str, x.tobytes())
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return (type(x).__name__, *(_canon(getattr(x, f.name)) for f in dataclasses.fields(x) if f.compare and f.name != "description"))
    if isinstance(x, (list, tuple)):
        return tuple(_canon(v) for v in x)
    if isinstance(x, dict):
        return tuple((k, _canon(v)) for k, v in x.items())
    if type(x).__module__.startswith("aliasing."):  # a plain class of the package (CheckerSpec)
        return (type(x).__name__, _canon(vars(x)))
    return x


def _written_default(key):
    d = key.default
    if isinstance(d, fr.Computed):
        return fr._resolve(d.value)() if d.value else ABSENT
    return d


def _sample(kind, section, key):
    if key.name == section.selector:
        return section.variant
    d = _written_default(key)
    if d is not ABSENT:
        return d
    if (kind, section.path, key.name) == ("scene", "textures.NAME", "border"):
        return [0.5] * parse_texture(TEXTURE_BASE[section.variant]).channels
    path = f"{section.path}.{key.name}" if section.path else key.name
    assert (kind, path) in SAMPLES, f"{kind} key {path} has no written default: give it a sample value in SAMPLES"
    return SAMPLES[(kind, path)]


def _message(excinfo) -> str:
    msg = str(excinfo.value)
    assert "\n" not in msg, f"a parser's message must be one line, got {msg!r}"
    return msg


# -- the page -------------------------------------------------------------------------------------
def test_committed_page_is_the_generated_one():
    page = ROOT / "docs" / "file-reference.md"
    assert page.read_text(encoding="utf-8") == fr.markdown(), (
        "docs/file-reference.md differs from the table in aliasing/file_reference.py: "
        "run `python -m aliasing.file_reference > docs/file-reference.md`")


def test_page_lists_every_key_of_both_files():
    page = fr.markdown()
    for kind in fr.FILES:
        for path, _key, _takers, _section in fr.rows(kind):
            assert f"| `{path}`" in page


def test_examples_parse(tmp_path):
    parse_scene(tomllib.loads(fr.SCENE_EXAMPLE), source="example", base=tmp_path)
    parse_study(tomllib.loads(fr.STUDY_EXAMPLE), source="example", base=tmp_path)


def test_the_parsers_keys_are_the_tables():
    assert tuple(_OBJ_KEYS) == OBJECT_TYPES
    for kind in fr.FILES:
        for _path, key, _takers, _section in fr.rows(kind):
            assert key.doc and "\n" not in key.doc, f"{kind} key {key.name}: one line of meaning"


# -- every key against its parser -------------------------------------------------------------------
@pytest.mark.parametrize("kind, section, key", CASES)
def test_key_is_accepted_with_its_default(kind, section, key, tmp_path):
    value = _sample(kind, section, key)
    given = _parse(kind, _build(kind, section, key, value)[0], tmp_path)
    if key.name == section.selector and key.default != section.variant:
        return  # the selector's default picks one variant only
    if _written_default(key) is ABSENT:
        return
    without = _parse(kind, _build(kind, section, key)[0], tmp_path)
    assert _canon(given) == _canon(without), f"{kind} key {key.name}: the documented default {key.default!r} is not the parser's"


def _wrong_type(key):
    return "x" if "table" in [a.strip() for a in key.type.split(" or ")] else {"x": 1}


@pytest.mark.parametrize("kind, section, key", [c for c in CASES if c.values[2].type != "any"])
def test_wrong_type_is_refused_naming_the_key(kind, section, key, tmp_path):
    data, where = _build(kind, section, key, _wrong_type(key))
    with pytest.raises(SceneError if kind == "scene" else StudyError) as e:
        _parse(kind, data, tmp_path)
    where = MESSAGE_PATH.get((kind, where), where)
    assert re.search(rf": {re.escape(where)}[ :]", _message(e)), f"the message does not name {where}: {e.value}"


def _outside(key):
    """Values just beyond each documented bound."""
    out = []
    for bound, is_open, sign in ((key.low, key.low_open, -1), (key.high, key.high_open, 1)):
        if bound is None:
            continue
        if is_open:
            out.append(bound)
        elif key.type.startswith("integer"):
            out.append(int(bound) + sign)
        else:
            out.append(bound + sign * 1e-9 * max(1.0, abs(bound)))
    return out


def _scalar_or_axis(key, v):
    return [v] if "[]" in key.type.split(" or ")[0] else v


RANGED = [c for c in CASES if c.values[2].low is not None or c.values[2].high is not None]
RANGED = [c for c in RANGED if re.fullmatch(r"(float|integer)( or \1\[\])?|(float|integer)\[\] or geometric", c.values[2].type)]


@pytest.mark.parametrize("kind, section, key", RANGED)
def test_documented_range_is_the_parsers(kind, section, key, tmp_path):
    for v in _outside(key):
        data, where = _build(kind, section, key, _scalar_or_axis(key, v))
        with pytest.raises(SceneError if kind == "scene" else StudyError) as e:
            _parse(kind, data, tmp_path)
        assert where in _message(e)
    if kind == "scene" and (key.type.startswith("integer") or key.name in ("near", "far", "proxy_radius", "proxy_height")):
        return  # at the bound these build large meshes or textures, meet the far / near ratio or stretch uv past its limit
    for bound, is_open in ((key.low, key.low_open), (key.high, key.high_open)):
        if bound is not None:
            v = bound if not is_open else bound + (1e-9 if bound == key.low else -1e-9) * max(1.0, abs(bound))
            _parse(kind, _build(kind, section, key, _scalar_or_axis(key, v))[0], tmp_path)


CHOICES = [c for c in CASES if c.values[2].type.startswith("string") and fr.choices(c.values[2], c.values[1], c.values[0])]


@pytest.mark.parametrize("kind, section, key", CHOICES)
def test_documented_choices_are_the_parsers(kind, section, key, tmp_path):
    listed = "[]" in key.type.split(" or ")[0]
    if key.name != section.selector:  # another variant's keys differ: the selector is tested by its variants' cases
        for c in fr.choices(key, section, kind):
            _parse(kind, _build(kind, section, key, [c] if listed else c)[0], tmp_path)
    data, where = _build(kind, section, key, ["nonesuch"] if listed else "nonesuch")
    with pytest.raises(SceneError if kind == "scene" else StudyError) as e:
        _parse(kind, data, tmp_path)
    assert where in _message(e)


def _sections():
    out = []
    for kind, sections in fr.FILES.items():
        for s in sections:
            names = [k.name for k in fr.section_keys(s) if not k.name.isupper()]
            if names or s.path == "tolerances":
                out.append(pytest.param(kind, s, id=f"{kind}:{s.path or 'top'}{'[' + s.variant + ']' if s.variant else ''}"))
    return out


@pytest.mark.parametrize("kind, section", _sections())
def test_unknown_key_gets_a_did_you_mean(kind, section, tmp_path):
    names = [k.name for k in fr.section_keys(section) if not k.name.isupper()] or ["rmse"]
    name = max(names, key=len)
    bad = next(b for b in (name[:-1] if name.endswith("s") else name + "s", name + "x") if b not in names)
    probe = fr.Key(bad, "any", doc="a misspelt key")
    data, where = _build(kind, section, probe, 1)
    with pytest.raises(SceneError if kind == "scene" else StudyError) as e:
        _parse(kind, data, tmp_path)
    msg = _message(e)
    assert f"(did you mean '{name}'?)" in msg and bad in msg
    assert where.rsplit(".", 1)[0] in msg if "." in where else True


# -- the JSON Schema ------------------------------------------------------------------------------
def _shipped():
    out = []
    for p in sorted(STUDIES.glob("*.toml")):
        data = tomllib.loads(p.read_text(encoding="utf-8"))
        if "shapes" in data:
            continue  # a mapping study (`aliasing mappings`, aliasing/distortion.py): neither file kind
        out.append(pytest.param("scene" if "objects" in data or "camera" in data else "study", data, id=p.name))
    return out


@pytest.mark.parametrize("kind, data", _shipped() + [pytest.param("scene", tomllib.loads(fr.SCENE_EXAMPLE), id="scene-example"),
                                                     pytest.param("study", tomllib.loads(fr.STUDY_EXAMPLE), id="study-example")])
def test_json_schema_accepts_the_shipped_files(kind, data):
    jsonschema = pytest.importorskip("jsonschema", reason="jsonschema is not installed")
    schema = fr.json_schema(kind)
    jsonschema.Draft202012Validator.check_schema(schema)
    errors = [f"{'.'.join(map(str, e.absolute_path))}: {e.message}" for e in jsonschema.Draft202012Validator(schema).iter_errors(data)]
    assert not errors, errors


def test_json_schema_refuses_what_the_parsers_refuse():
    jsonschema = pytest.importorskip("jsonschema", reason="jsonschema is not installed")
    scene, study = (jsonschema.Draft202012Validator(fr.json_schema(k)) for k in ("scene", "study"))
    objects = [{"type": "checker_plane"}]
    assert scene.is_valid({"objects": objects})
    for bad in ({"camera": {"fov": 60}, "objects": objects}, {"camera": {"fov_y": 180}, "objects": objects}, {},
                {"objects": [{"type": "cube", "repeats": 2}]}, {"objects": objects, "textures": {"t": {"kind": "file"}}},
                {"objects": objects, "textures": {"t": {"path": "x.png"}}}):
        assert not scene.is_valid(bad), bad
    assert study.is_valid({"axes": {"distance": {"geometric": [1, 64, 7]}}, "filters": ["bilinear", {"name": "aniso",
                           "options": {"max_aniso": [2, 4], "sigma": 1}}], "tolerances": {"rmse_edges": 0}})
    for bad in ({"axes": {"distanse": [1]}}, {"metrics": {"compute": ["blurr"]}}, {"tolerances": {"rmse": -1}},
                {"filters": [{"label": "x"}]}):
        assert not study.is_valid(bad), bad


def test_main_prints_the_page_and_the_schemas(capsys):
    assert fr.main([]) == 0
    assert capsys.readouterr().out == fr.markdown()
    assert fr.main(["--json-schema", "study"]) == 0
    assert json.loads(capsys.readouterr().out) == fr.json_schema("study")
    assert fr.main(["--json-schema", "nope"]) == 2
