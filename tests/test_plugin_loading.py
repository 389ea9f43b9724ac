"""Plug-ins without packaging (`aliasing.plugins`): a .py file named by ``--plugin`` or by a scene's
or study's ``plugins``, workers that get them without re-running the caller, a broken entry point
that stops only the commands asking for it, and studies run with two workers from a plain script
with no ``__main__`` guard, from ``python -`` and from a notebook executed by a Jupyter kernel."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
from plugin_sources import GREYED, small_study

from aliasing.cli import main
from aliasing.errors import PluginError
from aliasing.filters import filter_names, registry, unregister_filter
from aliasing.plugins import load_plugin

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "studies" / "oblique_plane.toml"

@pytest.fixture
def plugin_file(tmp_path):
    folder = tmp_path / "mine"
    folder.mkdir()
    path = folder / "greyish.py"
    path.write_text(GREYED.format(name="greyish", weight=0.75))
    yield path
    if "greyish" in filter_names():
        unregister_filter("greyish")


def test_plugin_flag_on_render_and_plan(plugin_file, tmp_path, capsys):
    out = tmp_path / "g.png"
    assert main(["render", str(SCENE), "--plugin", str(plugin_file), "--filter", "greyish", "-o", str(out)]) == 0
    assert out.stat().st_size > 0
    assert main(["plan", str(SCENE), "--plugin", str(plugin_file), "--filter", "greyish"]) == 0


def test_a_missing_or_failing_plugin_is_one_line_naming_it(tmp_path, capsys):
    assert main(["render", str(SCENE), "--plugin", str(tmp_path / "nope.py"), "-o", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert "--plugin" in err and "nope.py" in err and "does not exist" in err and len(err.strip().splitlines()) == 1
    bad = tmp_path / "bad.py"
    bad.write_text("import numpy\nraise_here = 1 / 0\n")
    assert main(["render", str(SCENE), "--plugin", str(bad), "-o", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert "bad.py" in err and "ZeroDivisionError" in err and "line 2" in err and len(err.strip().splitlines()) == 1
    with pytest.raises(PluginError, match="no module named 'no_such_plugin_module'"):
        load_plugin("no_such_plugin_module")


def test_a_scene_file_names_its_plugins_relative_to_itself(plugin_file, tmp_path):
    scene = SCENE.read_text()
    folder = plugin_file.parent
    (folder / "scene.toml").write_text('plugins = ["greyish.py"]\n' + scene.replace('filter = "bilinear"', 'filter = "greyish"'))
    assert main(["render", str(folder / "scene.toml"), "-o", str(tmp_path / "s.png")]) == 0
    from aliasing.scene import load_scene

    assert load_scene(folder / "scene.toml").render.filter == "greyish"


def test_a_study_names_its_plugin_and_its_two_workers_load_it(plugin_file, tmp_path):
    folder = plugin_file.parent
    (folder / "s.toml").write_text(small_study("greyish.py", ["bilinear", "greyish"]))
    assert main(["study", str(folder / "s.toml"), "-o", str(tmp_path / "r"), "--workers", "2", "-q"]) == 0
    df = pd.read_csv(tmp_path / "r" / "results.csv")
    assert sorted(set(df["filter"])) == ["bilinear", "greyish"]
    g, b = (df[df["filter"] == n].sort_values("obliquity")["rmse"].to_numpy() for n in ("greyish", "bilinear"))
    assert (g != b).all()  # the plug-in's own numbers, from the workers
    rec = json.loads((tmp_path / "r" / "study.json").read_text())
    assert any(p["kind"] == "file" and p["file"] == str(plugin_file) and p["filters"] == ["greyish"] for p in rec["plugins"])


def test_a_broken_entry_point_stops_only_the_commands_that_use_it(tmp_path, monkeypatch, capsys):
    site = tmp_path / "site"
    (site / "broken_filters-1.0.dist-info").mkdir(parents=True)
    (site / "broken_filters.py").write_text("import this_module_does_not_exist\n")
    (site / "broken_filters-1.0.dist-info" / "METADATA").write_text("Metadata-Version: 2.1\nName: broken-filters\nVersion: 1.0\n")
    (site / "broken_filters-1.0.dist-info" / "entry_points.txt").write_text("[aliasing.filters]\nbroken = broken_filters:DESCRIPTOR\n")
    monkeypatch.syspath_prepend(str(site))
    monkeypatch.setattr(registry, "_entry_points_loaded", False)
    monkeypatch.setattr(registry, "_BROKEN", {})
    with pytest.warns(RuntimeWarning, match="broken.*failed to load.*this_module_does_not_exist"):
        assert main(["render", str(SCENE), "--filter", "trilinear", "-o", str(tmp_path / "t.png")]) == 0
    capsys.readouterr()
    assert main(["render", str(SCENE), "--filter", "broken", "-o", str(tmp_path / "b.png")]) == 2
    err = capsys.readouterr().err
    assert "broken" in err and "this_module_does_not_exist" in err and "distribution broken-filters 1.0" in err
    assert len(err.strip().splitlines()) == 1


# A script as a user writes it: no __main__ guard, the filter defined in the script itself.
SCRIPT = '''
import sys
from aliasing.filters import FilterDescriptor, get_filter, register_filter
from aliasing.study.runner import run_study
from aliasing.study.spec import parse_study

def sample(texture, uv, jacobian, *, options=None, diagnostics=None):
    return 0.5 * get_filter("bilinear")(texture, uv, None) + 0.25

register_filter(FilterDescriptor("halved", sample), replace=True)
study = parse_study({{"axes": {{"distance": [4.0], "obliquity": [0.0, 75.0], "texture_size": [64], "checks": [8], "resolution": [24]}},
                     "filters": [{{"name": "bilinear"}}, {{"name": "halved"}}], "metrics": {{"compute": ["rmse"], "repeats": 1}}}})
df = run_study(study, {out!r}, workers=2, progress=False)
print("CELLS", len(df), sorted(set(df["filter"])), df[df["filter"] == "halved"]["rmse"].round(12).tolist())
'''


def _env():
    return dict(os.environ, PYTHONPATH=str(ROOT))


def test_a_script_without_main_guard_runs_a_two_worker_study(tmp_path):
    script = tmp_path / "sweep.py"
    script.write_text(SCRIPT.format(out=str(tmp_path / "r")))
    run = subprocess.run([sys.executable, str(script)], cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    assert "CELLS 4 ['bilinear', 'halved']" in run.stdout
    assert "2 processes" in run.stderr  # the cells ran on the pool, not in the calling process


def test_python_stdin_runs_a_two_worker_study(tmp_path):
    run = subprocess.run([sys.executable, "-"], input=SCRIPT.format(out=str(tmp_path / "r")), cwd=tmp_path, env=_env(),
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    assert "CELLS 4 ['bilinear', 'halved']" in run.stdout


def test_a_notebook_cell_filter_runs_a_two_worker_study(tmp_path):
    nbformat = pytest.importorskip("nbformat")
    from nbclient import NotebookClient

    src = SCRIPT.format(out=str(tmp_path / "r"))
    first, second = src.split("study = parse_study", 1)
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(first), nbformat.v4.new_code_cell("study = parse_study" + second)])
    NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute(
        env=_env())
    out = "".join(o.get("text", "") for c in nb.cells for o in c.get("outputs", []))
    assert "CELLS 4 ['bilinear', 'halved']" in out, out


def test_dask_worker_processes_run_the_plugin_text_that_was_loaded(plugin_file, tmp_path):
    """A Dask cluster's workers are other processes (on other machines, in general): they run the
    plug-in file's text as the study loaded it, even where the file is not on their disk."""
    from dask.distributed import LocalCluster

    from aliasing.study.runner import run_study
    from aliasing.study.spec import load_study

    folder = plugin_file.parent
    (folder / "s.toml").write_text(small_study("greyish.py", ["bilinear", "greyish"]))
    study = load_study(folder / "s.toml")
    local = run_study(study, tmp_path / "local", workers=1, progress=False)
    hidden = plugin_file.with_suffix(".hidden")
    plugin_file.rename(hidden)  # not on any worker's disk now
    try:
        with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
            remote = run_study(study, tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False)
    finally:
        hidden.rename(plugin_file)
    key = ["filter", "obliquity"]
    a, b = (df.sort_values(key)[key + ["rmse", "fingerprint"]].reset_index(drop=True) for df in (local, remote))
    pd.testing.assert_frame_equal(a, b)
    assert set(remote["filter"]) == {"bilinear", "greyish"}


def test_a_plugin_file_edited_after_loading_is_refused_before_a_study_runs(plugin_file, tmp_path):
    from aliasing.study.runner import run_study
    from aliasing.study.spec import load_study

    folder = plugin_file.parent
    (folder / "s.toml").write_text(small_study("greyish.py", ["bilinear", "greyish"]))
    study = load_study(folder / "s.toml")
    plugin_file.write_text(plugin_file.read_text().replace("WEIGHT = 0.75", "WEIGHT = 0.5"))
    with pytest.raises(PluginError, match="changed since it was loaded"):
        run_study(study, tmp_path / "r", workers=1, progress=False)
    load_plugin(str(plugin_file))  # loading it again takes the edit
    df = run_study(study, tmp_path / "r", workers=1, progress=False)
    assert set(df["filter"]) == {"bilinear", "greyish"}


def test_the_report_names_a_plugin_filter_that_is_not_installed_here():
    from aliasing.report.showcase import render_showcase

    study = {"scene": {"fov_y": 60.0, "plane_size": 40.0, "repeats": 20.0}, "textures": {},
             "plugins": [{"kind": "file", "file": "/elsewhere/ghost_filters.py", "filters": ["ghost"]}]}
    scenario = {"distance": 4.0, "obliquity": 60.0, "rotation": 0.0, "texture_size": 64, "checks": 8, "resolution": 32}
    show = render_showcase(study, scenario, ["bilinear", "ghost", "frames_from_elsewhere"], resolution=32)
    assert "not installed here" in show.skipped["ghost"] and "/elsewhere/ghost_filters.py" in show.skipped["ghost"]
    assert "made elsewhere" in show.skipped["frames_from_elsewhere"]
