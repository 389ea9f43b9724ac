"""Cells know their code (`aliasing.fingerprint`): a copy of the package, run as a user would, with
one built-in filter's source and one plug-in file edited between two runs into the same results
folder. Exactly those two methods' cells are computed again, and `aliasing check` against the first
run's table fails and names them; the other methods' cells are reused from the cache.

numba's cache is keyed by content (`aliasing.jit.PackageCacheLocator`), so the copy loads the
kernels the test session already compiled and only the edited module's own kernels compile."""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
from plugin_sources import GREYED, small_study

from aliasing.fingerprint import method_fingerprint
from aliasing.sources import kernel_digest, source_closure

ROOT = Path(__file__).resolve().parents[1]

STUDY = small_study("greyed.py", ["point", "bilinear", "trilinear", "greyed"], ("aliasing_error", "rmse", "psnr"))


def _run(args, cwd, pkg):
    env = dict(os.environ, PYTHONPATH=str(pkg))
    return subprocess.run([sys.executable, "-m", "aliasing", *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=600)


def _to_compute(stderr: str) -> int:
    m = re.search(r"cells, ([\d,]+) to compute", stderr)
    assert m, stderr
    return int(m.group(1).replace(",", ""))


@pytest.fixture(scope="module")
def copy(tmp_path_factory):
    """A copy of the package (as a user's checkout would be), a study beside a plug-in file."""
    base = tmp_path_factory.mktemp("fingerprint")
    pkg = base / "pkg"
    shutil.copytree(ROOT / "aliasing", pkg / "aliasing", ignore=shutil.ignore_patterns("__pycache__"))
    work = base / "work"
    work.mkdir()
    (work / "greyed.py").write_text(GREYED.format(name="greyed", weight=0.9))
    (work / "s.toml").write_text(STUDY)
    return pkg, work


def test_editing_a_filter_and_a_plugin_recomputes_exactly_their_cells_and_check_names_them(copy):
    pkg, work = copy
    first = _run(["study", "s.toml", "-o", "r", "--workers", "1", "-q"], work, pkg)
    assert first.returncode == 0, first.stderr
    assert _to_compute(first.stderr) == 8  # 2 scenarios x 4 methods
    before = pd.read_csv(work / "r" / "results.csv")
    assert before["fingerprint"].notna().all()
    shutil.copy(work / "r" / "results.csv", work / "baseline.csv")

    again = _run(["study", "s.toml", "-o", "r", "--workers", "1", "-q"], work, pkg)
    assert again.returncode == 0 and _to_compute(again.stderr) == 0, again.stderr  # nothing changed: all cached

    trilinear = pkg / "aliasing" / "filters" / "trilinear.py"
    src = trilinear.read_text()
    assert src.count("nearest=False") == 2
    trilinear.write_text(src.replace("nearest=False", "nearest=True"))  # trilinear now reads one level: its numbers move
    plugin = work / "greyed.py"
    plugin.write_text(plugin.read_text().replace("WEIGHT = 0.9", "WEIGHT = 0.8"))
    edited = _run(["study", "s.toml", "-o", "r", "--workers", "1", "-q"], work, pkg)
    assert edited.returncode == 0, edited.stderr
    assert _to_compute(edited.stderr) == 4  # trilinear's and greyed's two scenarios each, nothing else
    after = pd.read_csv(work / "r" / "results.csv")
    fp = {n: (set(before[before["filter"] == n]["fingerprint"]), set(after[after["filter"] == n]["fingerprint"]))
          for n in ("point", "bilinear", "trilinear", "greyed")}
    assert fp["point"][0] == fp["point"][1] and fp["bilinear"][0] == fp["bilinear"][1]
    assert fp["trilinear"][0] != fp["trilinear"][1] and fp["greyed"][0] != fp["greyed"][1]

    check = _run(["check", "r", "--baseline", "baseline.csv", "--json"], work, pkg)
    assert check.returncode == 1, check.stdout + check.stderr
    import json

    report = json.loads(check.stdout)
    moved = {s["method"] for s in report["summary"] if s["worse"] + s["better"] + s["changed"]}
    assert moved == {"trilinear", "greyed"}, report["summary"]  # named, and nothing else moved
    assert {m for m, c in report["code"].items() if c == "changed"} == {"trilinear", "greyed"}
    assert "trilinear" in check.stderr and "greyed" in check.stderr


def test_study_json_records_the_fingerprints_libraries_and_the_plugin_file(copy):
    import hashlib
    import json

    pkg, work = copy
    if not (work / "r" / "study.json").exists():
        assert _run(["study", "s.toml", "-o", "r", "--workers", "1", "-q"], work, pkg).returncode == 0
    rec = json.loads((work / "r" / "study.json").read_text())
    assert set(rec["fingerprints"]) >= {"point", "bilinear", "trilinear", "greyed", "reference"}
    assert "aliasing/filters/trilinear.py" in rec["fingerprints"]["trilinear"]["files"]
    assert "aliasing/filters/trilinear.py" not in rec["fingerprints"]["bilinear"]["files"]
    assert {"numpy", "numba", "OpenImageIO", "scikit-image", "flip-evaluator", "colour-science"} <= set(rec["libraries"])
    (plug,) = [p for p in rec["plugins"] if p["kind"] == "file"]
    assert plug["filters"] == ["greyed"]
    assert plug["sha256"] == hashlib.sha256((work / "greyed.py").read_bytes()).hexdigest()


def test_a_filter_fingerprint_covers_its_own_closure_and_not_other_filters():
    tri = method_fingerprint("trilinear")
    bil = method_fingerprint("bilinear")
    assert tri.common_digest == bil.common_digest  # the shared frame path
    assert tri.method_digest != bil.method_digest
    assert "aliasing/filters/_mip.py" in tri.files and "aliasing/filters/_mip.py" not in bil.files
    # the shared frame path holds the reference and the metrics, but no filter's own module
    common = source_closure(("aliasing.study.cells", "aliasing.reference", "aliasing.metrics"),
                            exclude={"aliasing.filters.trilinear", "aliasing.filters.bilinear"})
    assert "aliasing.reference" in common and "aliasing.metrics" in common and "aliasing.filters.trilinear" not in common


def test_the_kernel_cache_key_follows_imported_modules():
    """A kernel module's cache digest covers the modules it imports at import time (numba inlines
    them) and only those: _mip's depends on _common, bilinear's does not depend on _mip."""
    mip = source_closure(["aliasing.filters._mip"], top_level=True)
    assert "aliasing.filters._common" in mip and "aliasing.filters.lod" in mip
    assert "aliasing.filters._mip" not in source_closure(["aliasing.filters.bilinear"], top_level=True)
    assert kernel_digest(ROOT / "aliasing" / "filters" / "_mip.py") != kernel_digest(ROOT / "aliasing" / "filters" / "lod.py")
    assert kernel_digest(ROOT / "README.md") is None  # outside the package: numba's own locators


def test_a_peer_fingerprint_names_its_library_and_its_driver():
    pytest.importorskip("moderngl")
    from aliasing.methods import require_method

    require_method("gl:trilinear")
    fp = method_fingerprint("gl:trilinear")
    assert "aliasing/peers/gl.py" in fp.files and "<moderngl>" in fp.files
    assert fp.files["<GL_RENDERER>"]  # the driver (llvmpipe's Mesa release moves its numbers)
    assert fp.method_digest != method_fingerprint("oiio:trilinear").method_digest


SCRIPT_FILTER = '''
import sys
from aliasing.filters import FilterDescriptor, Option, get_filter, register_filter
from aliasing.fingerprint import method_fingerprint

K = {k}


def _scale(x):
    return K * x


def sample(texture, uv, jacobian, *, options=None, diagnostics=None):
    return _scale(get_filter("bilinear")(texture, uv, None))


register_filter(FilterDescriptor("scaled", sample, reads=frozenset({{"footprint"}}), options=(Option("sigma", float, 0.5, low=0.1, high=2.0),)))
print(method_fingerprint("scaled").method_digest)
'''


def test_a_script_filter_fingerprint_follows_its_helpers_and_constants_and_not_the_hash_seed(tmp_path):
    def digest(k, seed, stdin=False):
        script = tmp_path / f"f{k}.py"
        script.write_text(SCRIPT_FILTER.format(k=k))
        env = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONHASHSEED=str(seed))
        args = [sys.executable, "-"] if stdin else [sys.executable, str(script)]
        run = subprocess.run(args, input=script.read_text() if stdin else None, env=env, capture_output=True, text=True, timeout=300)
        assert run.returncode == 0, run.stderr
        return run.stdout.strip()

    same = {digest(1.0, seed) for seed in (1, 2, 3)}
    assert len(same) == 1  # the same script, any hash seed: one fingerprint (sets are sorted)
    assert digest(0.5, 1) not in same  # a constant its helper reads changed: another fingerprint
    assert len({digest(1.0, seed, stdin=True) for seed in (1, 2)}) == 1  # python -: no source, the code objects
