"""The HTML report: self-contained, every figure saved as PNG and SVG, checked in headless Chromium."""

import re

import pytest

from aliasing.cli import main
from aliasing.study.runner import run_study
from aliasing.study.spec import parse_study

from conftest import chromium, needs_chromium


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("report")
    study = parse_study({
        "axes": {"distance": [2.0, 6.0], "obliquity": [0.0, 75.0], "rotation": [0.0], "texture_size": [64], "checks": [8], "resolution": [48]},
        "filters": [{"name": n} for n in ("point", "bilinear", "mip_nearest", "trilinear", "rip", "aniso", "ewa", "sat", "reference")],
        "metrics": {"compute": ["aliasing_error", "moire", "blur", "rmse", "psnr", "ssim", "flicker"], "repeats": 1, "flicker_frames": 2},
    }, name="tiny")
    run_study(study, tmp / "results", workers=1, progress=False)
    out = tmp / "reports" / "tiny.html"
    assert main(["report", str(tmp / "results"), "-o", str(out)]) == 0
    return out


def test_report_is_self_contained_with_png_and_svg_beside_it(report):
    html = report.read_text()
    assert not re.search(r'(src|href)="https?://', html), "the report must not need the network"
    assert html.count('src="data:image/png;base64,') >= 10
    figdir = report.parent / "tiny_figures"
    pngs = sorted(figdir.glob("*.png"))
    assert len(pngs) >= 10 and all(p.with_suffix(".svg").stat().st_size > 0 for p in pngs)
    for section in ("Which filter wins where", "Pareto", "Method notes", "Environment and versions", "4/3", "CIEDE2000", "Heckbert"):
        assert section in html, section


@needs_chromium
def test_report_renders_in_headless_chromium(report, tmp_path):
    url = report.resolve().as_uri()
    dom = chromium(url, tmp_path / "u1", "--virtual-time-budget=5000", "--dump-dom")
    status = re.search(r'id="report-status"[^>]*>([^<]*)<', dom.stdout)
    assert status, dom.stderr[-2000:]
    n_img, broken = map(int, re.findall(r"\d+", status.group(1)))
    assert n_img >= 10 and broken == 0, status.group(1)
    errors = [line for line in dom.stderr.splitlines() if "CONSOLE" in line and ("error" in line.lower() or "Uncaught" in line)]
    assert not errors, errors
    shot = tmp_path / "shot.png"
    chromium(url, tmp_path / "u2", "--window-size=1300,3000", f"--screenshot={shot}")
    assert shot.stat().st_size > 50_000  # a real page, not a blank one


def test_report_errors(tmp_path):
    assert main(["report", str(tmp_path / "none"), "-o", str(tmp_path / "r.html")]) == 2
    assert main(["report", str(tmp_path), "-o", str(tmp_path / "r.pdf")]) == 2
