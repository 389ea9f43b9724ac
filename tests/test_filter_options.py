"""Filters declare their options: one `Option` schema checks the shared options of every filter
(`SHARED_OPTIONS`) and a filter's own (its descriptor's ``options``); a plug-in's own option goes
through a study file, a scene file and ``render()`` to its ``sample`` as ``options.sigma``, is part
of ``str(options)`` and of the cell key; descriptors are checked when made."""

import math
import pickle
import textwrap
from pathlib import Path

import numpy as np
import pytest

from aliasing.cli import main
from aliasing.errors import FilterError, SceneError, StudyError
from aliasing.filters import FilterDescriptor, FilterOptions, get_descriptor, register_filter, unregister_filter
from aliasing.filters.options import SHARED_NAMES, SHARED_OPTIONS, Option
from aliasing.methods import parse_method
from aliasing.render import render
from aliasing.scene import load_scene, parse_scene
from aliasing.study.cells import cell_key
from aliasing.study.spec import load_study, parse_study
from aliasing.texture import checkerboard

ROOT = Path(__file__).resolve().parents[1]
NAME = "flat_sigma"


def _flat(texture, uv, jacobian, *, options=None, diagnostics=None):
    """Every pixel sigma / 4: what reaches ``sample`` is visible in the frame."""
    return np.full((len(uv), texture.channels), options.sigma / 4.0 + (0.1 if options.mode == "gauss" else 0.0))


@pytest.fixture
def plugin():
    desc = register_filter(FilterDescriptor(
        NAME, _flat, reads=frozenset({"footprint"}), honours=("lod_bias",), summary="sigma / 4 everywhere", citation="a test",
        options=(Option("sigma", float, 1.0, low=0.1, high=4.0, doc="kernel width in texels"),
                 Option("mode", str, "box", choices=("box", "gauss"), doc="kernel shape"))))
    yield desc
    unregister_filter(NAME)


def _scene(render_table: dict) -> dict:
    return {"camera": {"position": [0, 0, 0], "target": [0, 0, 1], "fov_y": 60, "resolution": [16, 16]},
            "textures": {"t": {"kind": "checker", "size": 16, "checks": 4}},
            "objects": [{"type": "checker_plane", "texture": "t", "distance": 2.0, "obliquity": 0.0}],
            "render": render_table}


SCENE_FILE = """
[camera]
resolution = [16, 16]
[textures.t]
kind = "checker"
size = 16
checks = 4
[[objects]]
type = "checker_plane"
texture = "t"
distance = 2.0
obliquity = 0.0
[render]
filter = "{name}"
options = {{ sigma = {sigma} }}
"""


def _study(filters: str) -> str:
    return textwrap.dedent("""
        [axes]
        distance = [4.0]
        obliquity = [60.0]
        texture_size = [16]
        checks = [4]
        resolution = [16]

        [metrics]
        compute = ["rmse"]
        repeats = 1
        """) + textwrap.dedent(filters)


# -- the Option schema ----------------------------------------------------------------------------
def test_an_option_checks_type_range_choices_and_finiteness():
    sigma = Option("sigma", float, 1, low=0.1, high=4.0)
    assert sigma.default == 1.0 and isinstance(sigma.default, float)
    assert sigma.check(2, "x.sigma") == 2.0 and isinstance(sigma.check(2, "x.sigma"), float)  # an int for a float
    with pytest.raises(FilterError, match=r"^filters\[2\]\.options\.sigma must be in \[0\.1, 4\], got 9$"):
        sigma.check(9, "filters[2].options.sigma")
    for bad in (True, "1", None, [1.0]):  # a bool is not a number
        with pytest.raises(FilterError, match=r"x\.sigma must be a number"):
            sigma.check(bad, "x.sigma")
    with pytest.raises(FilterError, match="must be a finite number"):
        sigma.check(math.inf, "x.sigma")
    with pytest.raises(FilterError, match="must be a number.*got nan"):
        sigma.check(math.nan, "x.sigma")
    n = Option("taps", int, 4, low=1, high=8)
    for bad in (2.0, True, 0, 9):
        with pytest.raises(FilterError, match=r"taps must be a whole number in \[1, 8\]"):
            n.check(bad, "taps")
    mode = Option("mode", str, "box", choices=("box", "gauss"))
    with pytest.raises(FilterError, match=r"mode must be one of box, gauss, got 'gaus' \(did you mean 'gauss'\?\)"):
        mode.check("gaus", "mode")
    flag = Option("flag", bool, False)
    with pytest.raises(FilterError, match="flag must be true or false, got 1"):
        flag.check(1, "flag")


def test_an_option_is_checked_when_declared():
    with pytest.raises(FilterError, match=r"option 'sigma': the default must be in \[0\.1, 4\], got 9"):
        Option("sigma", float, 9.0, low=0.1, high=4.0)
    with pytest.raises(FilterError, match="must be an identifier"):
        Option("2x", float, 1.0)
    with pytest.raises(FilterError, match="type must be one of bool, int, float, str"):
        Option("x", list, [])
    with pytest.raises(FilterError, match=r"low \(2\) must be <= high \(1\)"):
        Option("x", float, 1.0, low=2, high=1)
    with pytest.raises(FilterError, match="the default must be one of a, b"):
        Option("x", str, "c", choices=("a", "b"))


# -- the shared options through the same schema ------------------------------------------------------
def test_the_shared_options_are_one_table_that_validates_filter_options():
    assert SHARED_NAMES == tuple(f for f in FilterOptions.__dataclass_fields__ if f != "params")
    assert all(getattr(FilterOptions(), o.name) == o.default for o in SHARED_OPTIONS)
    cases = [({"max_aniso": 0}, r"max_aniso must be in \[1, 1024\] \(GPUs offer 16\), got 0"),
             ({"max_aniso": 2000}, r"max_aniso must be in \[1, 1024\]"),
             ({"lod_rule": "gll"}, r"lod_rule must be one of gl, major, vulkan, got 'gll' \(did you mean 'gl'\?\)"),
             ({"derivatives": "quadd"}, "did you mean 'quad'"),
             ({"supersample": 65}, r"supersample must be a whole number in \[1, 64\]"),
             ({"supersample": 2.5}, "supersample must be a whole number"),
             ({"linear_light": 1}, "linear_light must be true or false"),
             ({"lod_bias": True}, "lod_bias must be a number"),
             ({"lod_bias": math.nan}, "lod_bias must be a number"),
             ({"min_lod": 3, "max_lod": 1}, r"min_lod \(3.0\) must be <= max_lod \(1.0\)")]
    for values, msg in cases:
        with pytest.raises(FilterError, match=msg):
            FilterOptions(**values)
        with pytest.raises(FilterError, match=r"render\.options\.\w+ .*" + msg.split(" ", 1)[1] if " " in msg else msg):
            FilterOptions.from_mapping(values, where="render.options")
    assert FilterOptions(lod_bias=-math.inf, min_lod=-math.inf).min_lod == -math.inf  # infinite clamps stay allowed
    assert FilterOptions(max_aniso=4).max_aniso == 4.0 and isinstance(FilterOptions(max_aniso=4).max_aniso, float)


def test_str_of_options_without_params_is_unchanged():
    """Results, baselines and cache keys compare on it."""
    assert str(FilterOptions()) == ("FilterOptions(lod_bias=0.0, min_lod=0.0, max_lod=1000.0, max_aniso=16.0, lod_rule=gl, "
                                    "derivatives=exact, linear_light=True, supersample=4)")
    assert str(FilterOptions(max_aniso=4, linear_light=False)) == (
        "FilterOptions(lod_bias=0.0, min_lod=0.0, max_lod=1000.0, max_aniso=4.0, lod_rule=gl, derivatives=exact, "
        "linear_light=False, supersample=4)")


def test_own_options_are_attributes_in_str_hashable_and_picklable():
    o = FilterOptions(params={"sigma": 0.5, "mode": "box"})
    assert o.params == (("mode", "box"), ("sigma", 0.5)) and o.sigma == 0.5 and o.mode == "box"
    assert str(o).endswith("supersample=4, mode='box', sigma=0.5)")
    assert pickle.loads(pickle.dumps(o)) == o and hash(o) == hash(FilterOptions(params=(("sigma", 0.5), ("mode", "box"))))
    with pytest.raises(AttributeError, match=r"no option 'sigm' \(did you mean 'sigma'\?\).*own options here: mode, sigma"):
        o.sigm  # noqa: B018
    with pytest.raises(FilterError, match="shared option"):
        FilterOptions(params={"lod_bias": 1.0})


# -- descriptors ------------------------------------------------------------------------------------
def test_a_descriptor_checks_its_options_and_fields():
    s = get_descriptor("bilinear").sample
    with pytest.raises(FilterError, match="'lod_bias' is a shared option"):
        FilterDescriptor("x", s, options=(Option("lod_bias", float, 0.0),))
    with pytest.raises(FilterError, match="declares the option 'sigma' twice"):
        FilterDescriptor("x", s, options=(Option("sigma", float, 1.0), Option("sigma", float, 2.0)))
    with pytest.raises(FilterError, match="options must hold"):
        FilterDescriptor("x", s, options=({"name": "sigma"},))
    with pytest.raises(FilterError, match=r"honours names 'lod_bais'.*did you mean 'lod_bias'"):
        FilterDescriptor("x", s, honours=("lod_bais",))
    assert FilterDescriptor("x", s).honours == SHARED_NAMES  # unsaid: every shared option, as before honours existed
    for kw, msg in [({"cost": -1.0}, "cost must be a finite number >= 0"), ({"cost": math.nan}, "cost must be"),
                    ({"storage": 4}, "storage must be a string"), ({"compile_cost": "5"}, "compile_cost must be"),
                    ({"diagnostics": "texels"}, "diagnostics must be a tuple"),
                    ({"maps": (("lod", "LOD"),)}, "maps must be a tuple of"),
                    ({"maps": (("lod", "LOD", "viridis"),)}, "maps draws 'lod', which is not one of its diagnostics"),
                    ({"texels": -1.0}, "texels must be a finite number >= 0 or None")]:
        with pytest.raises(FilterError, match=msg):
            FilterDescriptor("x", s, **kw)


@pytest.mark.parametrize("reads, storage, msg", [
    ({"footprint"}, "4/3", r"filter 'x': MIP storage \"4/3\" needs reads to hold \"mip\""),
    ({"footprint", "mip"}, "4", r"RIP storage \"4\" needs reads to hold \"rip\""),
    ({"footprint", "sat"}, "1", r"storage \"1\" \(the texture alone\) reads no mip, rip or sat"),
    ({"mip"}, "1", "reads no mip"),
])
def test_reads_and_storage_must_agree(reads, storage, msg):
    with pytest.raises(FilterError, match=msg):
        FilterDescriptor("x", get_descriptor("trilinear").sample, reads=frozenset(reads), storage=storage)


def test_builtin_descriptors_declare_what_they_honour():
    honours = {n: get_descriptor(n).honours for n in ("point", "bilinear", "trilinear", "aniso", "sat", "supersample")}
    assert honours["point"] == honours["bilinear"] == ()
    assert "max_aniso" in honours["aniso"] and "max_aniso" not in honours["trilinear"]
    assert honours["supersample"] == ("derivatives", "supersample") and honours["sat"] == ("derivatives",)
    tex = checkerboard(8, 2)
    assert get_descriptor("trilinear").storage_bytes(tex, None) == get_descriptor("trilinear").storage_bytes(tex, FilterOptions())


# -- through a study file ----------------------------------------------------------------------------
def test_a_plugin_option_goes_through_a_study_file(plugin, tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(_study(f"""
        [[filters]]
        name = "{NAME}"
        [[filters]]
        name = "{NAME}"
        options = {{ sigma = 0.5 }}
        [[filters]]
        name = "{NAME}"
        label = "wide"
        options = {{ sigma = 3, mode = "gauss" }}
        """))
    st = load_study(p)
    plain, half, wide = st.filters
    assert (plain.key, half.key, wide.key) == (NAME, f"{NAME}[sigma=0.5]", "wide")  # a label of its own where none is given
    assert plain.options.sigma == 1.0 and half.options.sigma == 0.5 and wide.options.sigma == 3.0 and wide.options.mode == "gauss"
    assert "sigma=0.5" in str(half.options) and "sigma=1.0" in str(plain.options)
    scenario = st.scenarios()[0]
    keys = {cell_key(st, scenario, f) for f in st.filters}
    assert len(keys) == 3  # the option is part of the cell's key
    # refusals name the field path
    for options, msg in [("{ sigma = 9 }", r"s\.toml: filters\[0\]\.options\.sigma must be in \[0\.1, 4\], got 9"),
                         ("{ sigmaa = 1.0 }", r"filters\[0\]\.options: unknown option 'sigmaa' \(did you mean 'sigma'\?\).*"
                                              r"flat_sigma's own: sigma, mode"),
                         ("{ mode = \"gaus\" }", r"filters\[0\]\.options\.mode must be one of box, gauss.*did you mean 'gauss'"),
                         ("{ max_aniso = 4 }", r"filters\[0\]\.options: flat_sigma cannot honour the option\(s\) max_aniso "
                                               r"\(flat_sigma honours: lod_bias\).*aniso, ewa")]:
        p.write_text(_study(f'[[filters]]\nname = "{NAME}"\noptions = {options}\n'))
        with pytest.raises(StudyError, match=msg):
            load_study(p)


def test_options_sweep_as_a_list_and_equal_entries_are_refused(plugin):
    st = parse_study({"filters": [{"name": NAME, "options": {"sigma": [0.5, 1.0, 2.0]}},
                                  {"name": "aniso", "label": "aniso", "options": {"max_aniso": [4, 16]}}]})
    assert [f.key for f in st.filters] == [f"{NAME}[sigma=0.5]", NAME, f"{NAME}[sigma=2]", "aniso[max_aniso=4]", "aniso[max_aniso=16]"]
    assert [f.options.sigma for f in st.filters[:3]] == [0.5, 1.0, 2.0]
    with pytest.raises(StudyError, match=r"filters\[0\]\.options\.sigma is an empty list"):
        parse_study({"filters": [{"name": NAME, "options": {"sigma": []}}]})
    with pytest.raises(StudyError, match=r"two entries with the filter key 'aniso\[max_aniso=4\]'"):
        parse_study({"filters": [{"name": "aniso", "options": {"max_aniso": 4}}, {"name": "aniso", "options": {"max_aniso": 4.0}}]})
    with pytest.raises(StudyError, match="two entries with the filter key 'trilinear'"):
        parse_study({"filters": ["trilinear", {"name": "trilinear", "options": {"lod_bias": 0.0}}]})


def test_builtin_filters_refuse_options_they_do_not_honour():
    with pytest.raises(StudyError, match=r"filters\[0\]\.options: trilinear cannot honour the option\(s\) max_aniso.*aniso, ewa"):
        parse_study({"filters": [{"name": "trilinear", "options": {"max_aniso": 4}}]})
    with pytest.raises(StudyError, match=r"filters\[0\]\.options\.max_aniso must be in \[1, 1024\]"):
        parse_study({"filters": [{"name": "aniso", "options": {"max_aniso": 0}}]})
    with pytest.raises(StudyError, match=r"lod_rule must be one of gl, major, vulkan, got 'gll' \(did you mean 'gl'\?\)"):
        parse_study({"filters": [{"name": "aniso", "options": {"lod_rule": "gll"}}]})
    with pytest.raises(StudyError, match=r"trilinear has no option 'sigma'|unknown option 'sigma'"):
        parse_study({"filters": [{"name": "trilinear", "options": {"sigma": 1.0}}]})
    # a default value is no change: accepted wherever
    assert parse_study({"filters": [{"name": "point", "options": {"max_aniso": 16}}]}).filters[0].key == "point"


def test_the_existing_studies_keep_their_filter_keys_and_options_text():
    full = load_study(ROOT / "studies" / "full.toml")
    assert [f.key for f in full.filters] == ["point", "bilinear", "mip_nearest", "trilinear", "trilinear (encoded-space MIP)",
                                             "trilinear (quad derivatives)", "rip", "aniso 4x", "aniso 16x", "ewa", "sat", "reference"]
    assert all(f.options.params == () and str(f.options).endswith("supersample=4)") for f in full.filters)
    for name in ("default", "peers", "textures", "ci_small", "cost_growth", "distortion_affine"):
        st = load_study(ROOT / "studies" / f"{name}.toml")
        assert all(not f.options.params and "[" not in f.key for f in st.filters), name


# -- through a scene file and render() ---------------------------------------------------------------
def test_a_plugin_option_goes_through_a_scene_file_to_sample(plugin, tmp_path, capsys):
    scene = parse_scene(_scene({"filter": NAME, "options": {"sigma": 2.0}}))
    assert scene.render.options.sigma == 2.0
    frame = render(scene)
    assert frame.mask.any() and np.allclose(frame.image[frame.mask], 0.5)
    # render() takes a table too, and fills the declared defaults where the options are the shared ones only
    assert np.allclose(render(scene, options={"sigma": 3.0, "mode": "gauss"}).image[frame.mask], 0.85)
    assert np.allclose(render(scene, options=FilterOptions()).image[frame.mask], 0.25)
    with pytest.raises(FilterError, match=r"options\.sigma must be in \[0\.1, 4\], got 0"):
        render(scene, options={"sigma": 0})
    with pytest.raises(FilterError, match=r"^options: trilinear has no option 'mode', 'sigma'; its own options: none"):
        render(scene, filter_name="trilinear", options=scene.render.options)  # given for another filter: refused
    # the scene's options meeting another filter (--filter): its own options are left out, as the shared ones it does not read
    assert render(scene, filter_name="bilinear").mask.any()
    for options, msg in [({"sigma": 9}, r"render\.options\.sigma must be in \[0\.1, 4\], got 9"),
                         ({"sigm": 1.0}, r"render\.options: unknown option 'sigm' \(did you mean 'sigma'\?\)"),
                         ({"lod_rule": "major"}, r"render\.options: flat_sigma cannot honour the option\(s\) lod_rule")]:
        with pytest.raises(SceneError, match=msg):
            parse_scene(_scene({"filter": NAME, "options": options}))
    with pytest.raises(SceneError, match=r"render\.options: bilinear cannot honour the option\(s\) lod_bias"):
        parse_scene(_scene({"options": {"lod_bias": 1.0}}))  # the default filter, bilinear, reads no level of detail
    # the CLI says it in one line, with the field
    p = tmp_path / "s.toml"
    for sigma, rc in ((9, 2), (0.4, 0)):
        p.write_text(SCENE_FILE.format(name=NAME, sigma=sigma))
        assert main(["render", str(p), "-o", str(tmp_path / "o.exr")]) == rc
        said = capsys.readouterr().err
        assert rc == 0 or "render.options.sigma must be in [0.1, 4], got 9" in said
    assert load_scene(p).render.options.sigma == 0.4


def test_the_reference_takes_any_options():
    scene = parse_scene(_scene({"filter": "reference", "options": {"lod_bias": 1.0}}))
    assert scene.render.options.lod_bias == 1.0


# -- plan --filter NAME ------------------------------------------------------------------------------
def test_plan_lists_a_filters_options(plugin, capsys):
    assert main(["plan", "--filter", NAME]) == 0
    out = capsys.readouterr().out
    assert "sigma / 4 everywhere" in out and "from: a test" in out
    sigma = next(ln for ln in out.splitlines() if ln.startswith("sigma "))
    assert all(w in sigma for w in ("own", "float", "in [0.1, 4]", "1", "kernel width in texels"))
    assert next(ln for ln in out.splitlines() if ln.startswith("mode ")).count("one of box, gauss") == 1
    assert next(ln for ln in out.splitlines() if ln.startswith("lod_bias ")).split()[1] == "shared"
    assert "not honoured" in out and "max_aniso" in out.split("not honoured")[1]
    assert main(["plan", str(ROOT / "studies" / "oblique_plane.toml"), "--filter", "aniso", "--options"]) == 0
    out = capsys.readouterr().out
    assert "footprints" in out and any(ln.startswith("max_aniso ") and "in [1, 1024]" in ln for ln in out.splitlines())
    assert main(["plan"]) == 2


def test_an_unknown_peer_prefix_lists_the_real_prefixes():
    with pytest.raises(FilterError, match=r"valid prefixes: gl: \(e\.g\. gl:\w+\), oiio: .*mitsuba:"):
        parse_method("softpipe:aniso2")


def test_a_study_run_reaches_sample_and_writes_the_options(plugin, tmp_path):
    import pandas as pd

    from aliasing.study.runner import run_study

    st = parse_study({"axes": {"distance": [4.0], "obliquity": [0.0], "texture_size": [16], "checks": [4], "resolution": [16]},
                      "filters": [{"name": NAME, "options": {"sigma": [0.5, 2.0]}}, "reference"],
                      "metrics": {"compute": ["rmse"], "repeats": 1}}, name="opts")
    run_study(st, tmp_path / "r", workers=1, progress=False)
    df = pd.read_csv(tmp_path / "r" / "results.csv").set_index("filter")
    assert sorted(df.index) == sorted([f"{NAME}[sigma=0.5]", f"{NAME}[sigma=2]", "reference"])
    assert "sigma=0.5" in df.loc[f"{NAME}[sigma=0.5]", "options"] and "sigma=2.0" in df.loc[f"{NAME}[sigma=2]", "options"]
    assert df.loc[f"{NAME}[sigma=0.5]", "rmse"] != df.loc[f"{NAME}[sigma=2]", "rmse"]  # each cell sampled with its own sigma
