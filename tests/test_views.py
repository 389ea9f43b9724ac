"""Footprint views: the geometry numerically, the pictures off screen against cached images
(pytest-pyvista), picking through VTK's interactor, and the vtk.js page in headless Chromium."""

import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from aliasing.scene import load_scene
from conftest import WEBGL_FLAGS, chromium, needs_chromium

ROOT = Path(__file__).resolve().parents[1]
pv = pytest.importorskip("pyvista")
pv.OFF_SCREEN = True
SCENE = ROOT / "studies" / "oblique_plane.toml"

# Image regression thresholds for pyvista.compare_images (vtkImageDifference's error summed over
# the image, as pytest-pyvista uses it). Measured 2026-12-13 on this view at WINDOW (VTK 9.7.2,
# EGL, Mesa llvmpipe), see test_image_thresholds_separate_noise_from_change: rendering the same
# view again differs by 0.0; colouring by anisotropy instead of LOD (only the scene panel's ray
# and footprint change colour) by 193; a LOD bias of 0.1 by 2620; one pixel row down by 12635.
# Failing at pytest-pyvista's default 500 catches every numerical change tried (5x margin below
# the smallest); warning at 50 flags a colour-only change too.
WINDOW = (1200, 700)
ERROR_VALUE, WARNING_VALUE = 500.0, 50.0


@pytest.fixture(scope="module")
def scene():
    return load_scene(SCENE)


def _views(scene, pixel=(256, 300), **kw):
    from aliasing.report.views import FootprintViews

    return FootprintViews(scene, [pixel], off_screen=True, window_size=WINDOW, **kw)


def _set_thresholds(verify_image_cache):
    verify_image_cache.error_value = ERROR_VALUE
    verify_image_cache.warning_value = WARNING_VALUE


def test_footprint_views_image(scene, verify_image_cache):
    """Against the cached picture (tests/image_cache/footprint_views_image.png), looked at when cached."""
    _set_thresholds(verify_image_cache)
    _views(scene).plotter.show()


def test_footprint_views_anisotropy_grid_image(scene, verify_image_cache):
    _set_thresholds(verify_image_cache)
    _views(scene, (200, 250), grid=4, colour_by="anisotropy").plotter.show()


def test_image_thresholds_separate_noise_from_change(scene):
    """The thresholds are meaningful: a second render of the cached view stays under the warning,
    a colour-only change goes over it, and a LOD bias of 0.1 over the failure threshold."""
    from aliasing.filters import FilterOptions

    cached = ROOT / "tests" / "image_cache" / "footprint_views_image.png"
    if not cached.is_file():
        pytest.skip("no cached image yet (pytest --add_missing_images)")
    assert pv.compare_images(_views(scene).plotter, str(cached)) < WARNING_VALUE
    assert pv.compare_images(_views(scene, colour_by="anisotropy").plotter, str(cached)) > WARNING_VALUE
    assert pv.compare_images(_views(scene, options=FilterOptions(lod_bias=0.1)).plotter, str(cached)) > ERROR_VALUE


def test_a_plugged_in_filter_gets_a_panel(scene):
    """The texture panels come from the descriptors: a filter registered with a ``view`` adds a
    panel with its title and curves, and the scene and close-up keep sharing the top row."""
    from aliasing.filters import FilterDescriptor, register_filter, unregister_filter
    from aliasing.filters.point import sample as point_sample
    from aliasing.footprint import UNIT_SQUARE, FootprintShape

    def view(texture, uv, jacobian, options):
        c = __import__("numpy").asarray(uv)[0] * [texture.width, texture.height]
        return FootprintShape("one texel: its square", "the nearest texel", curves=((c + UNIT_SQUARE, "region"),))

    register_filter(FilterDescriptor("one_texel", point_sample, view=view))
    try:
        v = _views(scene)
        assert v.plotter.shape == (2, 6)
        titles = list(v._titles.values())
        assert any(t.startswith("one texel: its square\nthe nearest texel") for t in titles)
        assert sum(t.startswith(("trilinear:", "RIP:", "anisotropic:", "EWA:")) for t in titles) == 4
        v.plotter.close()
    finally:
        unregister_filter("one_texel")


def test_clicking_a_pixel_of_the_image_selects_it(scene):
    """Real picking through VTK's interactor (off screen): a click at the display position of
    image pixel (200, 400) selects that pixel and redraws the close-up and texture panels."""
    v = _views(scene)
    pl = v.plotter
    pl.show(auto_close=False)
    before = v.footprint
    ren = pl.renderers[0]
    ren.SetWorldPoint(200.5, -400.5, 0.0, 1.0)
    ren.WorldToDisplay()
    dx, dy, _ = ren.GetDisplayPoint()
    pl.iren._mouse_left_button_click(int(round(dx)), int(round(dy)))
    assert v.selected == (200, 400)
    assert v.footprint is not before and v.footprint.col == 200 and v.footprint.row == 400
    # a click on the sky leaves the selection alone and says why
    ren.SetWorldPoint(10.5, -10.5, 0.0, 1.0)
    ren.WorldToDisplay()
    dx, dy, _ = ren.GetDisplayPoint()
    pl.iren._mouse_left_button_click(int(round(dx)), int(round(dy)))
    assert v.selected == (200, 400)
    pl.close()


def test_keys_step_through_the_given_pixels(scene):
    """n and b select the next and previous of the pixels given, through VTK's key events."""
    from aliasing.report.views import FootprintViews

    v = FootprintViews(scene, [(256, 300), (100, 200), (400, 480)], off_screen=True, window_size=WINDOW)
    v.plotter.show(auto_close=False)
    it = v.plotter.iren.interactor
    seen = []
    for key in "nnnb":
        it.SetKeyCode(key)
        it.SetKeySym(key)
        it.InvokeEvent("KeyPressEvent")
        seen.append(v.selected)
    assert seen == [(100, 200), (400, 480), (256, 300), (400, 480)]
    v.plotter.close()


@needs_chromium
def test_exported_html_renders_a_non_blank_canvas(scene, tmp_path):
    """The vtk.js page opens in headless Chromium (WebGL through SwiftShader) and draws the
    textured plane: a canvas in the DOM, and both checker colours on screen."""
    out = _views(scene).export_html(tmp_path / "views.html")
    html = out.read_text()
    assert not re.search(r'(src|href)="https?://', html), "the page must not need the network"
    assert html.count("class=\\\"panel-title\\\"") == 8 and "EWA: ellipse and weights" in html  # the panels' titles, overlaid
    dom = chromium(out.resolve().as_uri(), tmp_path / "u1", *WEBGL_FLAGS, "--virtual-time-budget=10000", "--dump-dom")
    assert "<canvas" in dom.stdout, dom.stderr[-2000:]
    assert dom.stdout.count('class="panel-title"') == 8  # the titles survive the page replacing its body
    shot = tmp_path / "shot.png"
    chromium(out.resolve().as_uri(), tmp_path / "u2", *WEBGL_FLAGS, "--window-size=1200,700", "--virtual-time-budget=10000",
             f"--screenshot={shot}")
    from aliasing.texture.io import read_image

    img = read_image(shot)[0][..., :3].mean(axis=2)
    assert img.std() > 0.1, "blank canvas"
    assert (img < 0.1).mean() > 0.02 and (img > 0.6).mean() > 0.02  # the checker's dark and light checks


def test_view_cli(tmp_path):
    from aliasing.cli import main

    out = tmp_path / "v.png"
    html = tmp_path / "v.html"
    assert main(["view", str(SCENE), "--pixel", "256,300", "--window", "900x500", "--screenshot", str(out), "--html", str(html)]) == 0
    assert out.stat().st_size > 10_000 and html.stat().st_size > 100_000
    assert not list(tmp_path.glob(".v.*"))  # atomic writes leave no temporary files
    for bad in (["--pixel", "10,10"], ["--pixel", "a,b"], ["--pixel", "9999,1"], ["--window", "10x10"], ["--grid", "-1"]):
        assert main(["view", str(SCENE), *bad, "--screenshot", str(out)]) == 2, bad
    assert main(["view", str(SCENE), "--screenshot", str(tmp_path / "v.jpg")]) == 2


XVFB, XDOTOOL = shutil.which("Xvfb"), shutil.which("xdotool")


@pytest.mark.skipif(XVFB is None or XDOTOOL is None, reason="Debian's xvfb and xdotool are not installed (.ci/run installs them)")
def test_interactive_window_picks_a_pixel_on_a_virtual_screen(scene, tmp_path):
    """`aliasing view` in a real window (Xvfb, Mesa's GLX on the CPU): a mouse click on image
    pixel (200, 400), sent by xdotool, selects it (the window reports each selection on stderr).
    Where the click lands is computed from the same layout off screen; one screen pixel spans 1.5
    image pixels at this size, so the selection is checked to within 3 pixels."""
    v = _views(scene)
    pl = v.plotter
    pl.render()
    ren = pl.renderers[0]
    ren.SetWorldPoint(200.5, -400.5, 0.0, 1.0)
    ren.WorldToDisplay()
    dx, dy, _ = ren.GetDisplayPoint()
    x, y = int(round(dx)), int(round(WINDOW[1] - dy))  # X11 counts rows from the top
    pl.close()
    display = f":{100 + os.getpid() % 400}"
    xvfb = subprocess.Popen([XVFB, display, "-screen", "0", f"{WINDOW[0] + 100}x{WINDOW[1] + 100}x24", "-nolisten", "tcp"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    env = {**os.environ, "DISPLAY": display}
    env.pop("PYVISTA_OFF_SCREEN", None)
    view = None
    try:
        time.sleep(1.0)
        view = subprocess.Popen([sys.executable, "-m", "aliasing.cli", "view", str(SCENE), "--window", f"{WINDOW[0]}x{WINDOW[1]}"],
                                env=env, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
        selections = []

        def next_selection(timeout):
            end = time.time() + timeout
            while time.time() < end:
                line = view.stderr.readline()
                if not line and view.poll() is not None:
                    break
                m = re.match(r"selected pixel (\d+),(\d+)", line)
                if m:
                    selections.append((int(m.group(1)), int(m.group(2))))
                    return selections[-1]
            pytest.fail(f"no selection reported (exit {view.poll()}); got {selections}")

        first = next_selection(120)  # the default pixel, once the window is up
        time.sleep(1.0)
        for args in (["mousemove", str(x), str(y)], ["mousedown", "1"], ["mouseup", "1"]):
            subprocess.run([XDOTOOL, *args], env=env, check=True, timeout=20)
            time.sleep(0.2)
        col, row = next_selection(60)
        assert (col, row) != first
        assert abs(col - 200) <= 3 and abs(row - 400) <= 3, (col, row)
    finally:
        if view is not None:
            view.kill()
            view.wait(timeout=20)
        xvfb.kill()
        xvfb.wait(timeout=20)
