"""Every third-party module the project imports comes from a distribution pyproject.toml declares
(directly, or as a dependency of one it declares), so a fresh `pip install -e '.[test]'` has it.

The environment this runs in may hold more than the project declares (a developer's machine did,
and hid a missing dependency from CI): so each module is traced to the distribution that installed
it, and that distribution must be in the closure of the declared requirements, not merely importable.
Three sources of modules: every import statement in the package, the tests and the benchmarks
(function-level imports included); the optional modules `aliasing.components` lists; and the modules
actually loaded, in a fresh interpreter, while the views export their vtk.js page (trame-pyvista
imports ``nest_asyncio2`` on that path without declaring it).
"""

import ast
import json
import re
import subprocess
import sys
import tomllib
from importlib import metadata
from pathlib import Path

import pytest
from packaging.requirements import Requirement

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _closure(requirements) -> set[str]:
    """Normalised names of the distributions the requirements bring, transitively (markers
    evaluated for this interpreter and the extras asked for)."""
    seen: set[str] = set()
    todo = [(Requirement(r), set()) for r in requirements]
    while todo:
        req, _ = todo.pop()
        name = _norm(req.name)
        key = name + "[" + ",".join(sorted(req.extras)) + "]"
        if key in seen:
            continue
        seen.add(key)
        try:
            reqs = metadata.requires(req.name) or []
        except metadata.PackageNotFoundError:
            continue  # declared but absent: the resolution test below names it
        for text in reqs:
            sub = Requirement(text)
            if sub.marker is not None:
                envs = [{"extra": e} for e in (req.extras or {""})] + [{"extra": ""}]
                if not any(sub.marker.evaluate(env) for env in envs):
                    continue
            todo.append((sub, set()))
    return {k.split("[")[0] for k in seen}


DECLARED = list(PYPROJECT["project"]["dependencies"])
EXTRAS = PYPROJECT["project"]["optional-dependencies"]
CORE = _closure(DECLARED)
WITH_EXTRAS = _closure(DECLARED + [r for reqs in EXTRAS.values() for r in reqs])
OWNERS = metadata.packages_distributions()


def _imports(paths) -> set[str]:
    """Top-level names of every absolute import in these files (function-level imports too)."""
    names = set()
    for path in paths:
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names.update(a.name.split(".")[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return names


def _third_party(names) -> set[str]:
    local = {"aliasing", "conftest", "tests", "benchmarks", "__future__"} | {p.stem for p in (ROOT / "tests").glob("*.py")}
    return {n for n in names if n not in sys.stdlib_module_names and n not in local and not n.startswith("_")}


def _unowned(modules, allowed: set[str]) -> list[str]:
    """Modules whose installing distribution is not in ``allowed`` (with who installed them)."""
    bad = []
    for m in sorted(modules):
        owners = {_norm(d) for d in OWNERS.get(m, [])}
        if not owners:
            bad.append(f"{m} (not installed here, or installed by no distribution)")
        elif not owners & allowed:
            bad.append(f"{m} (from {', '.join(sorted(owners))}, which pyproject.toml neither declares nor depends on)")
    return bad


def test_closure_is_computed_from_the_installed_metadata():
    # the oracle itself: a declared package and one of its declared dependencies are in, a package
    # nothing here depends on is out
    assert "numba" in CORE and "llvmlite" in CORE  # numba requires llvmlite
    assert "pytest" in WITH_EXTRAS and "pytest" not in CORE
    assert "hypothesis" in WITH_EXTRAS and "hypothesis" not in CORE


def test_every_declared_distribution_is_installed():
    missing = []
    for text in DECLARED + [r for reqs in EXTRAS.values() for r in reqs]:
        req = Requirement(text)
        if req.marker is not None and not req.marker.evaluate({"extra": ""}):
            continue
        try:
            metadata.version(req.name)
        except metadata.PackageNotFoundError:
            missing.append(req.name)
    assert not missing, f"declared but not installed: {missing} (pip install -e '.[test]')"


def test_the_package_imports_only_declared_distributions():
    from aliasing.components import COMPONENTS

    mods = _third_party(_imports((ROOT / "aliasing").rglob("*.py")))
    assert {"numpy", "numba", "pyvista"} <= mods  # the scan sees module-level and function-level imports
    # a module only an extra brings must be guarded: listed in aliasing.components with that extra
    in_extras = {m for _, (_, ms, fix) in COMPONENTS.items() if "[" in fix for m in ms}
    assert not _unowned(mods - in_extras, CORE), "the package imports modules pyproject.toml does not bring"
    assert not _unowned(mods & in_extras, WITH_EXTRAS)


def test_tests_and_benchmarks_import_only_declared_distributions():
    mods = _third_party(_imports(list((ROOT / "tests").glob("*.py")) + list((ROOT / "benchmarks").glob("*.py"))))
    assert not _unowned(mods, WITH_EXTRAS), "tests or benchmarks import modules no extra brings"


def test_optional_components_come_from_declared_distributions():
    from aliasing.components import COMPONENTS

    core = {m for feat, (_, mods, fix) in COMPONENTS.items() if fix == "pip install -e ." for m in mods}
    extra = {m for _, (_, mods, _) in COMPONENTS.items() for m in mods}
    assert not _unowned(core, CORE)
    assert not _unowned(extra, WITH_EXTRAS)


CHILD = r"""
import json, sys
import pyvista as pv
pv.OFF_SCREEN = True
from aliasing.report.views import FootprintViews
from aliasing.scene import load_scene
views = FootprintViews(load_scene(sys.argv[1]), off_screen=True, window_size=(600, 400))
views.export_html(sys.argv[2])
# top-level modules loaded from files (synthetic ones such as cython_runtime have no file), with
# the file they came from (VTK registers a package again under another name: "vtk_module")
print(json.dumps({n: m.__file__ for n, m in list(sys.modules.items()) if "." not in n and getattr(m, "__file__", None)}))
"""


def test_modules_loaded_by_the_html_export_come_from_declared_distributions(tmp_path):
    pytest.importorskip("pyvista")
    proc = subprocess.run([sys.executable, "-c", CHILD, str(ROOT / "studies" / "oblique_plane.toml"), str(tmp_path / "v.html")],
                          capture_output=True, text=True, timeout=300, env={"PYVISTA_OFF_SCREEN": "true", **__import__("os").environ})
    assert proc.returncode == 0, proc.stderr[-2000:]
    loaded = json.loads(proc.stdout.strip().splitlines()[-1])
    assert {"trame_vtk", "nest_asyncio2"} <= set(loaded), "the export path did not load trame: the test checks nothing"
    by_file = _owners_by_file()
    bad = []
    for name in sorted(_third_party(loaded)):
        path = str(Path(loaded[name]).resolve())
        if path.startswith(str(ROOT)):
            continue
        owners = {_norm(d) for d in OWNERS.get(name, [])} or by_file.get(path, set())
        if not owners & CORE:
            bad.append(f"{name} ({path}: from {', '.join(sorted(owners)) or 'no distribution'})")
    assert not bad, "the --html export loads modules pyproject.toml does not bring"


def _owners_by_file() -> dict[str, set[str]]:
    """Installed file -> the distributions whose RECORD lists it."""
    out: dict[str, set[str]] = {}
    for dist in metadata.distributions():
        for f in dist.files or ():
            if f.suffix == ".py":
                out.setdefault(str(Path(dist.locate_file(f)).resolve()), set()).add(_norm(dist.metadata["Name"]))
    return out
