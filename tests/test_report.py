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
        "metrics": {"compute": ["aliasing_error", "moire", "blur", "blur_magnified", "rmse", "psnr", "ssim", "flicker"], "repeats": 1,
                    "flicker_frames": 2},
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
    pngs = sorted(p for p in figdir.glob("*.png") if p.stem != "footprints")  # the 3D views' screenshot has no SVG
    assert len(pngs) >= 10 and all(p.with_suffix(".svg").stat().st_size > 0 for p in pngs)
    for section in ("Findings", "Winners per obliquity", "Pareto", "Method notes", "Environment and versions", "4/3", "CIEDE2000", "Heckbert"):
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


def test_report_errors(tmp_path, capsys):
    assert main(["report", str(tmp_path / "none"), "-o", str(tmp_path / "r.html")]) == 2
    assert main(["report", str(tmp_path), "-o", str(tmp_path / "r.pdf")]) == 2
    # a study without the metrics the report is built on: a clear error naming them
    study = parse_study({"axes": {"distance": [2.0], "obliquity": [60.0], "rotation": [0.0], "texture_size": [32], "checks": [4],
                                  "resolution": [32]},
                         "filters": [{"name": "bilinear"}, {"name": "reference"}],
                         "metrics": {"compute": ["rmse"], "repeats": 1}}, name="few")
    run_study(study, tmp_path / "results", workers=1, progress=False)
    capsys.readouterr()
    assert main(["report", str(tmp_path / "results"), "-o", str(tmp_path / "r.html")]) == 2
    err = capsys.readouterr().err
    assert "aliasing_error" in err and "blur" in err and "[metrics] compute" in err


def test_report_embeds_the_footprint_views(report):
    """The 3D views of the report's scenario: an off-screen PNG inline, and the vtk.js page
    embedded (base64, opened on request) and saved beside the report."""
    import base64

    html = report.read_text()
    assert 'id="footprints"' in html and "No 3D views" not in html
    b64 = re.search(r'<script type="application/octet-stream" id="views-page">(.*?)</script>', html, re.S).group(1).strip()
    page = base64.b64decode(b64).decode()
    assert page == (report.parent / "tiny_figures" / "footprints.html").read_text()
    assert "vtk" in page.lower() and len(page) > 100_000
    assert (report.parent / "tiny_figures" / "footprints.png").stat().st_size > 10_000


@needs_chromium
def test_report_opens_its_interactive_views_in_chromium(report, tmp_path):
    """With #interactive-views the report's own script decodes the embedded page into an iframe."""
    from conftest import WEBGL_FLAGS

    dom = chromium(report.resolve().as_uri() + "#interactive-views", tmp_path / "u", *WEBGL_FLAGS, "--virtual-time-budget=10000",
                   "--dump-dom")
    frame = re.search(r'<iframe id="views-frame"[^>]*srcdoc="([^"]{0,200})', dom.stdout)
    assert frame, dom.stderr[-2000:]
    assert frame.group(1).lower().startswith("&lt;!doctype html&gt;")
    errors = [line for line in dom.stderr.splitlines() if "CONSOLE" in line and "Uncaught" in line]
    assert not errors, errors


def test_report_blanks_are_hatched_not_zero(report):
    """The issue's two blanks, in the fixture's study: no under-sampled pixel facing the plane
    (aliasing error at obliquity 0, every distance) and no resolvable one at the farthest distance
    facing it (blur_magnified at 6, 0; blur, over every pixel, is defined there). The table holds
    NaN with the pixel count 0 and a note; the heatmaps hatch those cells "n/a" with the note's
    reason, never a number; the findings count them."""
    from matplotlib.patches import Rectangle

    from aliasing.report import figures as F
    from aliasing.study.runner import load_results

    df = load_results(report.parent.parent / "results")
    df = df[df["method"] != "reference"]
    facing, far = df[df["obliquity"] == 0], df[(df["obliquity"] == 0) & (df["distance"] == df["distance"].max())]
    assert facing["aliasing_error"].isna().all() and (facing["undersampled_px"] == 0).all()
    assert facing["notes"].str.contains("aliasing_error: NaN, no under-sampled pixel").all()
    assert far["blur_magnified"].isna().all() and (far["resolvable_px"] == 0).all()
    assert far["notes"].str.contains("blur_magnified: NaN, no resolvable").all() and df["blur"].notna().all()
    dist, obl = sorted(df["distance"].unique()), sorted(df["obliquity"].unique())
    for metric, blank in (("aliasing_error", [(0, j) for j in range(len(dist))]), ("blur_magnified", [(0, len(dist) - 1)])):
        fig = F.heatmaps(df, metric, "viridis")
        for ax in [a for a in fig.axes if a.get_title()]:
            at = {(round(t.get_position()[1]), round(t.get_position()[0])): t.get_text() for t in ax.texts}
            hatched = {(round(p.get_y() + 0.5), round(p.get_x() + 0.5)) for p in ax.patches if isinstance(p, Rectangle) and p.get_hatch()}
            for cell in blank:
                assert at[cell] == "n/a" and cell in hatched, (metric, ax.get_title(), cell, at)
            assert all(v != "n/a" for c, v in at.items() if c not in blank)  # the defined cells keep their numbers
        note = " ".join(t.get_text() for t in fig.texts)
        assert "hatched n/a" in note and ("no under-sampled pixel" if metric == "aliasing_error" else "no resolvable pixel") in note
    html = report.read_text()
    assert f"Aliasing error is undefined in {len(dist)} of {len(dist) * len(obl)} scenarios" in html
    assert f"Blur magnified is undefined in 1 of {len(dist) * len(obl)} scenarios" in html and "Blur is undefined" not in html


def test_report_showcase_is_large_with_its_rule_and_crop(report):
    """The showcase renders at 512 x 512 though the study ran at 48 x 48, says which rule chose it,
    and draws the crop (a quarter of the width) from the 512 frame."""
    from html import unescape

    from matplotlib.image import imread

    html = unescape(report.read_text())
    assert "rendered at 512 x 512 pixels (the study measured it at 48 x 48)" in html
    assert "Chosen by a rule: the study's most oblique plane (obliquity 75°" in html
    box = re.search(r"The crop \(rows (\d+)–(\d+), columns (\d+)–(\d+)\)", html)
    r0, r1, c0, c1 = map(int, box.groups())
    assert (r1 - r0, c1 - c0) == (64, 128) and 0 <= r0 and r1 <= 512 and 0 <= c0 and c1 <= 512
    shot = imread(report.parent / "tiny_figures" / "showcase.png")
    assert shot.shape[1] > 1000  # three frames a row, each several hundred pixels wide


def test_report_takes_peers_named_with_a_colon(report, tmp_path, monkeypatch):
    """A peer's rows (here a copy of trilinear's, as "gl:trilinear", twice as fast) join every
    table, finding and figure of the report; the showcase renders it through its method (the GL
    peer on llvmpipe) and the agreement table sets it beside our trilinear, which it implements
    (rows copied from trilinear's and the same rule: it agrees on most pixels)."""
    import shutil

    import pandas as pd

    from aliasing.report import showcase, views_job, write_report

    class NoViews:
        def result(self):
            return {"error": "not needed here"}

    monkeypatch.setattr(views_job, "start_report_views", lambda *a, **k: NoViews())
    monkeypatch.setattr(showcase, "SHOWCASE_MIN_RESOLUTION", 64)  # the peer's rows are the point here, not the pictures
    res = tmp_path / "results"
    shutil.copytree(report.parent.parent / "results", res)
    df = pd.read_csv(res / "results.csv")
    peer = df[df["method"] == "trilinear"].assign(filter="gl:trilinear", method="gl:trilinear")
    peer["time_shade_s"] /= 2
    pd.concat([df, peer]).to_csv(res / "results.csv", index=False)
    out = write_report(res, tmp_path / "peer.html")
    html = out.read_text()
    assert "Not rendered here" not in html
    row = re.search(r"<td>gl:trilinear</td><td>trilinear</td><td>([0-9.]+)%</td>", html)
    assert row and float(row.group(1)) > 50, "the agreement table pairs the peer with the filter it implements"
    assert html.count("gl:trilinear") >= 6  # summary, means table, fronts, storage, ...
    assert "1.333x (closed form 4/3): mip_nearest" in html and "gl:trilinear" in re.search(r"Storage paid[^<]*", html).group(0)


def test_report_without_3d_views_says_why(tmp_path, monkeypatch):
    """Where VTK cannot render off screen the report is still written, and says what to install."""
    from aliasing.report import views_job as views

    assert "error" in views.render_report_views({"camera": {"fov_y": "wide"}}, tmp_path / "f")  # a failing child process
    class Failed:
        def result(self):
            return {"error": "VTK could not render (test)"}

    monkeypatch.setattr(views, "start_report_views", lambda *a, **k: Failed())
    from aliasing.report import showcase

    monkeypatch.setattr(showcase, "SHOWCASE_MIN_RESOLUTION", 64)  # the message is the point here, not the pictures
    study = parse_study({"axes": {"distance": [2.0], "obliquity": [60.0], "rotation": [0.0], "texture_size": [32], "checks": [4],
                                  "resolution": [32]},
                         "filters": [{"name": "bilinear"}, {"name": "reference"}],
                         "metrics": {"compute": ["aliasing_error", "blur", "rmse"], "repeats": 1}}, name="noviews")
    run_study(study, tmp_path / "results", workers=1, progress=False)
    assert main(["report", str(tmp_path / "results"), "-o", str(tmp_path / "r.html")]) == 0
    assert "No 3D views in this report: VTK could not render (test)" in (tmp_path / "r.html").read_text()
