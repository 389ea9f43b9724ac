"""Footprint views: the geometry numerically, the pictures off screen (pyvista)."""

from pathlib import Path

import numpy as np
import pytest

from aliasing.scene import load_scene

ROOT = Path(__file__).resolve().parents[1]
pv = pytest.importorskip("pyvista")
pv.OFF_SCREEN = True


@pytest.mark.parametrize("pixel", [(256, 300), (100, 200), (400, 480), (256, 170)])
def test_footprint_corners_map_back_to_the_pixel_corners(pixel):
    from aliasing.report.views import pixel_footprint

    scene = load_scene(ROOT / "studies" / "oblique_plane.toml")
    corners, uv = pixel_footprint(scene, *pixel)
    cam = scene.camera
    back = cam.project(cam.to_camera(corners))
    c, r = pixel
    np.testing.assert_allclose(back, [[c, r], [c + 1, r], [c + 1, r + 1], [c, r + 1]], atol=1e-9)
    # the corners lie on the plane and the uv corners are the plane's coordinates there
    from aliasing.geometry.primitives import checker_plane_frame

    centre, e_s, e_t, normal = checker_plane_frame(cam, distance=4.0, obliquity=75.0)
    np.testing.assert_allclose((corners - centre) @ normal, 0, atol=1e-9)
    s, t = (corners - centre) @ e_s, (corners - centre) @ e_t
    np.testing.assert_allclose(uv, np.stack([s, t], 1) * 20 / 40 + 10, atol=1e-9)


def test_views_render_off_screen_and_are_not_blank(tmp_path):
    from aliasing.report.views import texture_view, world_view

    scene = load_scene(ROOT / "studies" / "oblique_plane.toml")
    for pl in (world_view(scene, [(256, 300)], off_screen=True, window_size=(400, 300)),
               texture_view(scene, 256, 300, off_screen=True, window_size=(900, 260))):
        img = pl.screenshot(return_img=True)
        pl.close()
        assert img.std() > 10  # not a blank canvas


def test_view_cli_screenshot_and_errors(tmp_path):
    from aliasing.cli import main

    out = tmp_path / "v.png"
    assert main(["view", str(ROOT / "studies" / "oblique_plane.toml"), "--pixel", "256,300", "--screenshot", str(out)]) == 0
    assert out.stat().st_size > 1000 and (tmp_path / "v_texture.png").stat().st_size > 1000
    assert main(["view", str(ROOT / "studies" / "oblique_plane.toml"), "--pixel", "10,10", "--screenshot", str(out)]) == 2  # sky
    assert main(["view", str(ROOT / "studies" / "oblique_plane.toml"), "--pixel", "a,b", "--screenshot", str(out)]) == 2
