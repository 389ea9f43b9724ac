"""Honest fallbacks: a missing optional module or a renderer that cannot start is named with its
actual cause and the fix that matches it; no command answers with a traceback."""

import os
import sys
from pathlib import Path

import pytest

from aliasing import components
from aliasing.cli import main
from aliasing.errors import MissingComponentError
from aliasing.report.views_job import _why_no_views, render_report_views

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "studies" / "oblique_plane.toml"


def _hide(monkeypatch, tmp_path, module):
    """Make ``module`` unimportable here and in child processes (a sitecustomize that blocks it)."""
    site = tmp_path / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text(f"import sys\nsys.modules[{module!r}] = None\n")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(site), str(ROOT), os.environ.get("PYTHONPATH", "")]))
    monkeypatch.setitem(sys.modules, module, None)


def test_require_names_the_module_and_the_install_command(monkeypatch, tmp_path):
    _hide(monkeypatch, tmp_path, "nest_asyncio2")
    assert components.missing("html") == ["nest_asyncio2"]
    with pytest.raises(MissingComponentError, match=r"'nest_asyncio2'.*pip install -e \."):
        components.require("html")
    components.require("views")  # the others are untouched


def test_view_html_without_nest_asyncio2_is_one_line_naming_it(monkeypatch, tmp_path, capsys):
    _hide(monkeypatch, tmp_path, "nest_asyncio2")
    rc = main(["view", str(SCENE), "--pixel", "192,288", "--html", str(tmp_path / "v.html")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1, err
    assert "nest_asyncio2" in err and "pip install" in err and "Traceback" not in err
    assert not (tmp_path / "v.html").exists()


def test_an_unguarded_import_error_is_one_line_too(monkeypatch, capsys):
    import aliasing.plan

    def boom(*a, **k):
        raise ModuleNotFoundError("No module named 'somewhere_else'", name="somewhere_else")

    monkeypatch.setattr(aliasing.plan, "make_plan", boom)
    rc = main(["plan", str(SCENE)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "somewhere_else" in err and "pip install -e ." in err and len(err.splitlines()) == 1, err


def test_report_views_name_the_missing_module_not_mesa(monkeypatch, tmp_path):
    _hide(monkeypatch, tmp_path, "nest_asyncio2")
    import tomllib

    views = render_report_views(tomllib.loads(SCENE.read_text()) | {"camera": {**tomllib.loads(SCENE.read_text())["camera"],
                                                                              "resolution": [64, 64]}},
                                tmp_path / "fig", window_size=(600, 400))
    assert "error" in views
    assert "nest_asyncio2" in views["error"] and "pip install" in views["error"]
    assert "Mesa" not in views["error"]


@pytest.mark.parametrize("answer, rc, stderr, expect, not_expect", [
    ({}, -11, "", ["signal 11", "Mesa"], []),
    ({}, 1, "vtkEGLRenderWindow: failed to initialize EGL display", ["exit 1", "EGL display", "Mesa"], []),
    ({"error_type": "RuntimeError", "error_message": "Could not create an OpenGL context", "stage": "rendering"}, 1, "",
     ["RuntimeError", "OpenGL context", "Mesa"], []),
    ({"error_type": "ValueError", "error_message": "bad pixel", "stage": "rendering"}, 1, "",
     ["ValueError: bad pixel", "aliasing view"], ["Mesa"]),
    ({"error_type": "ModuleNotFoundError", "error_message": "No module named 'trame_vtk'", "stage": "exporting"}, 1, "",
     ["trame_vtk", "pip install -e ."], ["Mesa"]),
])
def test_why_no_views_matches_the_fix_to_the_cause(answer, rc, stderr, expect, not_expect):
    why = _why_no_views(answer, rc, stderr)
    for e in expect:
        assert e in why, why
    for e in not_expect:
        assert e not in why, why
