"""Filters a user plugs in: a 4 x 4 supersampled bilinear filter defined only here goes through
`aliasing render --filter`, `aliasing plan`, a study (its worker processes too), `aliasing check`
and the report, with no edit to the project; once through the ``aliasing.filters`` entry-point
group (as a user's own package provides it), once through `register_filter` (as a script does)."""

import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from aliasing.cli import main
from aliasing.errors import FilterError
from aliasing.filters import FilterDescriptor, filter_names, get_descriptor, register_filter, registry, unregister_filter
from aliasing.texture import checkerboard

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "studies" / "oblique_plane.toml"

# The plug-in, as a user would write it in their own package: N x N bilinear lookups spread over
# the pixel's footprint uv + J [-1/2, 1/2]^2 (texels), averaged: brute-force supersampling.
PLUGIN = '''
"""4 x 4 supersampled bilinear: the mean of 16 bilinear lookups on a grid over the footprint."""
import numpy as np

from aliasing.filters import FilterDescriptor, get_filter

N = 4


def sample(texture, uv, jacobian, *, options=None, diagnostics=None):
    bilinear = get_filter("bilinear")
    uv = np.asarray(uv, dtype=float)
    jac = np.asarray(jacobian, dtype=float)
    size = np.array([texture.width, texture.height], dtype=float)
    offsets = (np.arange(N) + 0.5) / N - 0.5
    acc = np.zeros((len(uv), texture.channels))
    for ox in offsets:
        for oy in offsets:
            acc += bilinear(texture, uv + (jac @ np.array([ox, oy])) / size, None)
    if diagnostics is not None:
        diagnostics["texels"] = np.full(len(uv), 4 * N * N)
    return acc / (N * N)


DESCRIPTOR = FilterDescriptor("ss4", sample, reads=frozenset({"footprint"}), storage="1", cost=16.0, diagnostics=("texels",),
                              citation="brute-force supersampling", summary="4 x 4 bilinear lookups over the footprint")
'''

STUDY = """
[axes]
distance = [4.0]
obliquity = [0.0, 80.0]
texture_size = [64]
checks = [8]
resolution = [48]

[[filters]]
name = "bilinear"
[[filters]]
name = "ss4"
[[filters]]
name = "reference"

[metrics]
compute = ["aliasing_error", "blur", "rmse", "psnr"]
repeats = 1
"""


@pytest.fixture
def entry_point_plugin(tmp_path, monkeypatch):
    """A distribution on sys.path whose entry point in group aliasing.filters names the plug-in."""
    site = tmp_path / "site"
    (site / "aliasing_ss4-1.0.dist-info").mkdir(parents=True)
    (site / "aliasing_ss4.py").write_text(textwrap.dedent(PLUGIN))
    (site / "aliasing_ss4-1.0.dist-info" / "METADATA").write_text("Metadata-Version: 2.1\nName: aliasing-ss4\nVersion: 1.0\n")
    (site / "aliasing_ss4-1.0.dist-info" / "entry_points.txt").write_text("[aliasing.filters]\nss4 = aliasing_ss4:DESCRIPTOR\n")
    monkeypatch.syspath_prepend(str(site))
    monkeypatch.setenv("PYTHONPATH", str(site))
    monkeypatch.setattr(registry, "_entry_points_loaded", False)
    yield
    registry._REGISTRY.pop("ss4", None)
    registry._FROM_ENTRY_POINTS.pop("ss4", None)


def test_an_entry_point_filter_appears_in_render_plan_study_check_and_report(entry_point_plugin, tmp_path, capsys):
    assert "ss4" in filter_names()  # found through the entry point, loaded on the first look-up
    assert main(["render", str(SCENE), "--filter", "ss4", "-o", str(tmp_path / "ss4.png")]) == 0
    assert (tmp_path / "ss4.png").stat().st_size > 0
    capsys.readouterr()
    assert main(["plan", str(SCENE), "--filter", "ss4"]) == 0
    said = capsys.readouterr()
    assert "ss4 chooses levels from the Jacobian" in said.out + said.err
    study = tmp_path / "s.toml"
    study.write_text(STUDY)
    # two scenarios on two worker processes: the workers find the plug-in by its entry point
    assert main(["study", str(study), "-o", str(tmp_path / "r"), "--workers", "2", "--report", str(tmp_path / "r.html")]) == 0
    df = pd.read_csv(tmp_path / "r" / "results.csv")
    ss4, bil = df[df["filter"] == "ss4"].set_index("obliquity"), df[df["filter"] == "bilinear"].set_index("obliquity")
    assert len(ss4) == 2 and np.isfinite(ss4["rmse"]).all()
    # supersampling over the footprint removes most of bilinear's aliasing at 80 degrees
    assert ss4.loc[80.0, "aliasing_error"] < 0.6 * bil.loc[80.0, "aliasing_error"]
    assert (ss4["texels_per_pixel"] == 64).all()
    assert main(["check", str(tmp_path / "r"), "--baseline", str(tmp_path / "r" / "results.csv")]) == 0
    html = (tmp_path / "r.html").read_text()
    assert "ss4" in html and "4 x 4 supersampled bilinear" in html  # in the tables and the method notes


def test_a_script_registers_a_filter_with_register_filter(tmp_path):
    ns = {}
    exec(compile(textwrap.dedent(PLUGIN), "<script>", "exec"), ns)
    desc = FilterDescriptor("ss4_script", ns["sample"], reads=frozenset({"footprint"}), cost=16.0)
    register_filter(desc)
    try:
        assert get_descriptor("ss4_script") is desc
        from aliasing.render import render
        from aliasing.scene import load_scene

        frame = render(load_scene(SCENE), filter_name="ss4_script")
        assert frame.mask.any() and np.isfinite(frame.image).all()
        # a constant texture stays constant through the plug-in as through every filter
        tex = checkerboard(32, 1, colors=((0.3, 0.3, 0.3), (0.3, 0.3, 0.3)))
        out = desc.sample(tex, np.array([[0.2, 0.7]]), np.array([[[5.0, 1.0], [0.5, 3.0]]]))
        assert np.allclose(out, 0.3, atol=1e-12)
    finally:
        unregister_filter("ss4_script")
    assert "ss4_script" not in filter_names()


def test_registration_refuses_what_would_be_ambiguous():
    builtin = get_descriptor("trilinear")
    with pytest.raises(FilterError, match="built-in filter and cannot be replaced"):
        register_filter(FilterDescriptor("trilinear", builtin.sample))
    with pytest.raises(FilterError, match="other than 'reference'"):
        FilterDescriptor("reference", builtin.sample)
    with pytest.raises(FilterError, match="reads must be a subset"):
        FilterDescriptor("x", builtin.sample, reads=frozenset({"mipmap"}))
    with pytest.raises(FilterError, match="takes a FilterDescriptor"):
        register_filter(builtin.sample)
