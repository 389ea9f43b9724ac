"""A plug-in filter's output where it enters the frame (issue 36): whatever ``sample`` returns
(any shape, dtype or value), or raises, the frame is either exactly the colours it returned
scattered into the covered pixels, or one FilterError line naming the filter and its module;
never a read past an array, a numba typing traceback or a NaN frame. Built-in filters are not
checked (no per-frame cost)."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from aliasing import render as render_module
from aliasing.cli import main
from aliasing.errors import FilterError
from aliasing.filters import FilterDescriptor, register_filter, unregister_filter
from aliasing.limits import MAX_COLOUR
from aliasing.render import render
from aliasing.scene import parse_scene

SCENE = {"camera": {"resolution": [8, 8]}, "textures": {"t": {"kind": "checker", "size": 8, "checks": 2}},
         "objects": [{"type": "checker_plane", "obliquity": 60, "repeats": 4, "size": 40}]}
FAST = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])


class Returns:
    """A plug-in whose ``sample`` returns (or raises) whatever the test sets."""

    def __init__(self):
        self.value = None
        self.diagnostics = {}

    def sample(self, texture, uv, jacobian, *, options=None, diagnostics=None):
        if diagnostics is not None:
            diagnostics.update(self.diagnostics)
        if isinstance(self.value, BaseException):
            raise self.value
        return self.value(len(uv)) if callable(self.value) else self.value


@pytest.fixture(scope="module")
def plugin():
    ret = Returns()
    register_filter(FilterDescriptor("plug_out", ret.sample, reads=frozenset({"footprint"})), replace=True)
    scene = parse_scene(SCENE)
    frags = render(scene, filter_name="bilinear", diagnostics=True).fragments
    yield ret, scene, frags
    unregister_filter("plug_out")


def _one_line(e) -> str:
    msg = str(e.value)
    assert "\n" not in msg and "filter 'plug_out' (from " in msg, msg
    return msg


def _valid(out, n, channels) -> bool:
    """The contract: an np.ndarray (n, C), C in 1, 3, 4 or the texture's channels, float32 or
    float64, every value finite within +-MAX_COLOUR."""
    return (isinstance(out, np.ndarray) and out.dtype in (np.float32, np.float64) and out.ndim == 2 and out.shape[0] == n
            and out.shape[1] in (1, 3, 4, channels) and bool(np.all(np.abs(out.astype(np.float64)) <= MAX_COLOUR)))


SPECIAL = [np.nan, np.inf, -np.inf, 1e39, 1e300, -1e300, MAX_COLOUR, MAX_COLOUR * (1 + 1e-9), -5.0, 2.4e-15]
DTYPES = ["float64", "float32", "float16", "int64", "int32", "uint8", "bool", "complex128", "object", "U3"]


@st.composite
def outputs(draw):
    """(how to make the output from n, a description): arrays of many shapes, dtypes and values,
    lists, scalars and None."""
    kind = draw(st.sampled_from(["array"] * 6 + ["list", "scalar", "none"]))
    if kind == "none":
        return lambda n: None
    if kind == "scalar":
        return lambda n: 0.5
    dtype = draw(st.sampled_from(DTYPES))
    rows = draw(st.sampled_from(["n", "n-1", "n+1", "1", "0"]))
    tail = draw(st.sampled_from([(3,), (1,), (4,), (2,), (5,), (), (3, 1)]))
    special = draw(st.one_of(st.none(), st.sampled_from(SPECIAL)))
    where = draw(st.floats(0, 1))
    seed = draw(st.integers(0, 2**16))

    def make(n):
        r = {"n": n, "n-1": n - 1, "n+1": n + 1, "1": 1, "0": 0}[rows]
        vals = np.random.default_rng(seed).random((r,) + tail)
        if special is not None and vals.size:
            vals.flat[int(where * (vals.size - 1))] = special
        if dtype == "U3":
            out = np.full(vals.shape, "a", dtype="U3")
        else:
            with np.errstate(all="ignore"):
                out = vals.astype(dtype)
        return out.tolist() if kind == "list" else out

    return make


@settings(max_examples=300, **FAST)
@given(make=outputs())
def test_any_plugin_output_gives_its_exact_colours_or_one_line_naming_the_filter(plugin, make):
    ret, scene, frags = plugin
    n = int(frags.mask.sum())
    out = make(n)
    ret.value = lambda _n: out
    if _valid(out, n, 1):
        frame = render(scene, filter_name="plug_out", fragments=frags)
        # the scatter's rule, from numpy: grey repeats into RGB, a fourth channel is dropped
        want = np.repeat(out[:, :1], 3, axis=1) if out.shape[1] == 1 else out[:, :3]
        np.testing.assert_array_equal(frame.image[frags.mask], want.astype(np.float64))
        assert np.all(frame.image[~frags.mask] == scene.render.background)
    else:
        with pytest.raises(FilterError) as e:
            render(scene, filter_name="plug_out", fragments=frags)
        _one_line(e)


@pytest.mark.parametrize("make, words", [
    (lambda n: np.zeros((n - 1, 3)), "shape (%d, 3) for %d pixels"),  # was: one pixel of heap memory (6.3e+116)
    (lambda n: np.zeros((1, 3)), "shape (1, 3)"),
    (lambda n: np.zeros((0, 3)), "shape (0, 3)"),
    (lambda n: [[0.5] * 3] * n, "returned list, not an array"),
    (lambda n: None, "returned NoneType"),
    (lambda n: np.zeros(n), "shape (%d,)"),
    (lambda n: np.zeros((n, 3), np.complex128), "dtype complex128"),
    (lambda n: np.zeros((n, 3), np.float16), "dtype float16"),
    (lambda n: np.zeros((n, 3), np.int64), "dtype int64"),
    (lambda n: np.full((n, 3), np.nan), "NaN, inf or values beyond"),
    (lambda n: np.full((n, 3), 1e39), "NaN, inf or values beyond"),  # finite in float64, inf in the float32 EXR
])
def test_each_bad_output_is_named(plugin, make, words):
    ret, scene, frags = plugin
    n = int(frags.mask.sum())
    ret.value = make
    with pytest.raises(FilterError) as e:
        render(scene, filter_name="plug_out", fragments=frags)
    msg = _one_line(e)
    assert (words % ((n - 1, n) if words.count("%d") == 2 else (n,) * words.count("%d"))) in msg, msg
    assert "(N, C)" in msg or f"({n}, C)" in msg or "finite" in msg, msg


def test_a_plugin_exception_is_one_line_naming_filter_module_and_type(plugin):
    ret, scene, frags = plugin
    ret.value = ValueError("sigma is\nnegative")
    with pytest.raises(FilterError) as e:
        render(scene, filter_name="plug_out", fragments=frags)
    msg = _one_line(e)
    assert f"(from {__name__}) raised ValueError in its sample: sigma is negative" in msg, msg
    assert isinstance(e.value.__cause__, ValueError)  # the original, for a debugger


def test_declared_diagnostics_must_be_filled(plugin):
    ret, scene, frags = plugin
    n = int(frags.mask.sum())
    desc = FilterDescriptor("plug_diag", ret.sample, reads=frozenset({"footprint"}), diagnostics=("lod",),
                            maps=(("lod", "level of detail", "viridis"),))
    register_filter(desc, replace=True)
    try:
        ret.value, ret.diagnostics = (lambda k: np.zeros((k, 3))), {}
        with pytest.raises(FilterError, match=r"filter 'plug_diag' .*declares the diagnostic 'lod' but did not fill it") as e:
            render(scene, filter_name="plug_diag", fragments=frags, diagnostics=True)
        assert "\n" not in str(e.value)
        ret.diagnostics = {"lod": np.zeros(n - 1)}
        with pytest.raises(FilterError, match=r"diagnostics\['lod'\] has shape \(%d,\) for %d pixels" % (n - 1, n)):
            render(scene, filter_name="plug_diag", fragments=frags, diagnostics=True)
        ret.diagnostics = {"lod": np.arange(n, dtype=float)}
        frame = render(scene, filter_name="plug_diag", fragments=frags, diagnostics=True)
        np.testing.assert_array_equal(frame.diagnostics["lod"], np.arange(n))
        # without diagnostics asked for, none is required
        ret.diagnostics = {}
        assert np.isfinite(render(scene, filter_name="plug_diag", fragments=frags).image).all()
    finally:
        unregister_filter("plug_diag")


def test_a_plugin_fused_pass_is_checked_too(plugin):
    ret, scene, frags = plugin

    def shade(texture, fragments, idx, image, options, diagnostics):
        image.reshape(-1, 3)[idx] = ret.value
        return True

    register_filter(FilterDescriptor("plug_fused", ret.sample, shade=shade), replace=True)
    try:
        ret.value = 0.25
        assert np.all(render(scene, filter_name="plug_fused", fragments=frags).image[frags.mask] == 0.25)
        ret.value = np.nan
        with pytest.raises(FilterError, match=r"filter 'plug_fused' .*its shade pass wrote NaN"):
            render(scene, filter_name="plug_fused", fragments=frags)
        ret.value = "x"  # numpy refuses to write a string into the float image: the plug-in's exception
        with pytest.raises(FilterError, match=r"filter 'plug_fused' .*raised ValueError in its shade pass"):
            render(scene, filter_name="plug_fused", fragments=frags)
    finally:
        unregister_filter("plug_fused")


def test_builtin_filters_are_not_checked(plugin, monkeypatch):
    _, scene, frags = plugin

    def refuse(*a, **k):
        raise AssertionError("a built-in filter's output was checked")

    monkeypatch.setattr(render_module, "_check_colours", refuse)
    monkeypatch.setattr(render_module, "_check_values", refuse)
    monkeypatch.setattr(render_module, "_call_plugin", refuse)
    for name in ("point", "bilinear", "trilinear", "aniso", "ewa", "sat", "supersample"):
        assert np.isfinite(render(scene, filter_name=name, fragments=frags).image).all()


PLUGIN_NAN = '''
import numpy as np
from aliasing.filters import FilterDescriptor, register_filter

def sample(texture, uv, jacobian, *, options=None, diagnostics=None):
    return np.full((len(uv), texture.channels), np.nan)

register_filter(FilterDescriptor("nan_filter", sample), replace=True)
'''


def test_a_study_with_a_nan_plugin_fails_in_one_line(tmp_path, capsys):
    """Was: exit 0, NaN metrics and empty notes."""
    (tmp_path / "nan_plugin.py").write_text(textwrap.dedent(PLUGIN_NAN))
    (tmp_path / "s.toml").write_text(textwrap.dedent('''
        plugins = ["nan_plugin.py"]
        [axes]
        distance = [4]
        obliquity = [60]
        resolution = [8]
        texture_size = [16]
        checks = [4]
        [[filters]]
        name = "nan_filter"
        [metrics]
        compute = ["rmse"]
        repeats = 1
        '''))
    try:
        rc = main(["study", str(tmp_path / "s.toml"), "-o", str(tmp_path / "r"), "-q", "--workers", "1"])
    finally:
        from aliasing.filters import registry

        registry._REGISTRY.pop("nan_filter", None)
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ": error: " in ln]
    assert rc == 2 and len(lines) == 1 and "filter 'nan_filter'" in lines[0] and "NaN" in lines[0], err
    assert "Traceback" not in err
