"""The footprint views' numbers, without VTK (aliasing.pixel_footprints): the exact footprint
geometry against the camera and the plane, and each panel's numbers against its filter."""

import math
from pathlib import Path

import numpy as np
import pytest

from aliasing.filters.lod import LOD_RULE_CODES, rho_of
from aliasing.scene import load_scene

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "studies" / "oblique_plane.toml"


@pytest.fixture(scope="module")
def scene():
    return load_scene(SCENE)


@pytest.mark.parametrize("pixel", [(256, 300), (100, 200), (400, 480), (256, 170)])
def test_footprint_corners_map_back_to_the_pixel_corners(scene, pixel):
    from aliasing.geometry.primitives import checker_plane_frame
    from aliasing.pixel_footprints import pixel_footprint

    corners, uv = pixel_footprint(scene, *pixel)
    cam = scene.camera
    back = cam.project(cam.to_camera(corners))
    c, r = pixel
    np.testing.assert_allclose(back, [[c, r], [c + 1, r], [c + 1, r + 1], [c, r + 1]], atol=1e-9)
    # the corners lie on the plane and the uv corners are the plane's coordinates there
    centre, e_s, e_t, normal = checker_plane_frame(cam, distance=4.0, obliquity=75.0)
    np.testing.assert_allclose((corners - centre) @ normal, 0, atol=1e-9)
    s, t = (corners - centre) @ e_s, (corners - centre) @ e_t
    np.testing.assert_allclose(uv, np.stack([s, t], 1) * 20 / 40 + 10, atol=1e-9)


def test_neighbouring_footprints_tile_the_surface(scene):
    """The close-up's pixel lattice: a pixel's right and lower edges are its neighbours' left and
    upper edges, so the footprints tile the surface with no gap or overlap."""
    from aliasing.pixel_footprints import pixel_footprints

    c, r = 256, 300
    corners, _ = pixel_footprints(scene, [(c, r), (c + 1, r), (c, r + 1)])
    np.testing.assert_allclose(corners[0, [1, 2]], corners[1, [0, 3]], atol=1e-12)
    np.testing.assert_allclose(corners[0, [3, 2]], corners[2, [0, 1]], atol=1e-12)


def test_each_panel_shows_what_its_filter_computes(scene):
    """The square, rectangle and probes come from the filters' own diagnostics and formulas."""
    from aliasing.filters import FilterOptions
    from aliasing.pixel_footprints import footprint

    fp = footprint(scene, 256, 300)
    j, opts = fp.jacobian, FilterOptions()
    rho = rho_of(j[0, 0], j[0, 1], j[1, 0], j[1, 1], LOD_RULE_CODES[opts.lod_rule], 1.0)
    assert fp.lod > 0 and 2.0 ** fp.lod == pytest.approx(rho, rel=1e-12)  # the MIP square's side is rho
    # RIP: per-axis extents are the footprint's bounding box
    assert fp.lod == pytest.approx(fp.shapes["trilinear"].values["lod"], abs=1e-15)
    lod_uv = fp.shapes["rip"].values["lod_uv"]
    assert 2.0 ** lod_uv[1] == pytest.approx(abs(j[1, 0]) + abs(j[1, 1]), rel=1e-12)
    # aniso: ceil(P_max / P_min) probes, evenly along the major axis through the centre
    pmax, pmin = sorted(np.linalg.svd(j, compute_uv=False))[::-1]
    probes, axis = fp.shapes["aniso"].values["probes"], fp.shapes["aniso"].values["axis"]
    assert len(probes) == math.ceil(pmax / pmin - 1e-12)
    assert fp.anisotropy == pytest.approx(fp.shapes["aniso"].values["anisotropy"], rel=1e-15)
    np.testing.assert_allclose(probes.mean(axis=0), fp.centre, atol=1e-9)
    steps = np.diff(probes, axis=0)
    np.testing.assert_allclose(steps, np.broadcast_to(axis / len(probes), steps.shape), atol=1e-9)
    # EWA: the weights the panel draws sum to one over the blended levels
    ewa = fp.shapes["ewa"]
    entries = ewa.values["entries"]
    assert ewa.weights.sum() == pytest.approx(1.0, abs=1e-12) and len(ewa.points) == len(ewa.weights)
    assert ewa.values["lod"] == pytest.approx(entries[0]["level"] + (1 - entries[0]["weight"].sum()), abs=1e-12)


def test_a_plugged_in_filter_gets_its_own_panel_numbers(scene):
    """A filter registered with a ``view`` gets a shape in every footprint, in registration
    order after the built-in ones; a view returning anything else is named in a clear error."""
    from aliasing.errors import ViewError
    from aliasing.filters import FilterDescriptor, register_filter, unregister_filter
    from aliasing.filters.point import sample as point_sample
    from aliasing.footprint import UNIT_SQUARE, FootprintShape
    from aliasing.pixel_footprints import footprint

    def view(texture, uv, jacobian, options):
        c = np.asarray(uv)[0] * [texture.width, texture.height]
        return FootprintShape("one texel", "the nearest texel", curves=((c + UNIT_SQUARE, "region"),))

    register_filter(FilterDescriptor("one_texel", point_sample, view=view))
    try:
        fp = footprint(scene, 256, 300)
        assert list(fp.shapes)[-1] == "one_texel" and list(fp.shapes)[:4] == ["trilinear", "rip", "aniso", "ewa"]
        np.testing.assert_allclose(fp.shapes["one_texel"].bounds_points().mean(axis=0), fp.centre, atol=1e-12)
    finally:
        unregister_filter("one_texel")
    register_filter(FilterDescriptor("bad_view", point_sample, view=lambda *a: "a square"))
    try:
        with pytest.raises(ViewError, match="bad_view.*FootprintShape"):
            footprint(scene, 256, 300)
    finally:
        unregister_filter("bad_view")


def test_the_numbers_need_no_vtk():
    import subprocess
    import sys

    code = ("import sys; sys.modules['pyvista'] = None; sys.modules['vtk'] = None\n"
            "from aliasing.pixel_footprints import footprint\nfrom aliasing.scene import load_scene\n"
            f"print(footprint(load_scene({str(SCENE)!r}), 256, 300).lod)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-1500:]
    assert float(out.stdout.strip()) > 0
