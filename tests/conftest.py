"""Shared test helpers: exact-projection cameras, per-triangle coverage counts, headless Chromium."""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest
from hypothesis import settings

from aliasing.camera import Camera
from aliasing.geometry import Mesh
from aliasing.raster import rasterize


# property tests draw the same examples on every run and machine (seeded, as every random generator
# in the tests is): a CI run cannot fail on an example no local run drew, and a failure reproduces
settings.register_profile("seeded", derandomize=True, database=None)
settings.load_profile("seeded")


def pixel_camera(width=48, height=48, projection="orthographic") -> Camera:
    """An orthographic camera whose projection is exact in floating point: one world unit per
    pixel (ortho_height = H), so pixel column c = W/2 + x and row r = H/2 - y with no rounding."""
    return Camera(position=(0, 0, 0), target=(0, 0, 1), up=(0, 1, 0), width=width, height=height,
                  projection=projection, ortho_height=float(height), near=0.01, far=100.0)


def screen_to_world(cam: Camera, cols, rows, z):
    """World points that `pixel_camera` projects to (cols, rows) at camera depth z. (Looking down
    world +z with y up, the camera's x axis is world -x: the world is right-handed.)"""
    cols, rows, z = np.broadcast_arrays(np.asarray(cols, float), np.asarray(rows, float), np.asarray(z, float))
    return cam.to_world(np.stack([cols - cam.width / 2, cam.height / 2 - rows, z], axis=-1))


def coverage_count(cam: Camera, positions, triangles, uv=None) -> np.ndarray:
    """How many of the triangles cover each pixel centre, each triangle rasterized on its own."""
    positions = np.asarray(positions, float)
    if uv is None:
        uv = np.zeros((len(positions), 2))
    count = np.zeros((cam.height, cam.width), dtype=np.int64)
    for tri in np.asarray(triangles):
        count += rasterize(Mesh(positions, uv, tri[None, :]), cam).mask
    return count


def points_in_polygon(poly, px, py, margin=1e-9):
    """Strictly inside (+1), strictly outside (-1) or within ``margin`` of the edge (0) for a
    convex polygon given counter-clockwise or clockwise; an independent oracle for coverage."""
    poly = np.asarray(poly, float)
    n = len(poly)
    d = []
    for k in range(n):
        a, b = poly[k], poly[(k + 1) % n]
        e = (b[0] - a[0]) * (py - a[1]) - (b[1] - a[1]) * (px - a[0])
        d.append(e / np.hypot(*(b - a)))
    d = np.stack(d)
    if np.sum(d > 0) < np.sum(d < 0):
        d = -d
    inside = np.all(d > margin, axis=0)
    outside = np.any(d < -margin, axis=0)
    return np.where(inside, 1, np.where(outside, -1, 0))


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
# Flags as the machine's probe starts Chromium as root with the network closed; WebGL through
# SwiftShader (software) for the vtk.js pages, since there is no GPU.
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--enable-logging=stderr", "--v=0"]
WEBGL_FLAGS = ["--use-angle=swiftshader", "--enable-unsafe-swiftshader"]
needs_chromium = pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed (.ci/run installs it)")


def chromium(url, profile, *args, timeout=180):
    """Run headless Chromium on ``url`` with a fresh ``profile`` directory and extra ``args``
    (``--dump-dom``, ``--screenshot=PATH``, ``--window-size=W,H``...); the CompletedProcess."""
    return subprocess.run([CHROMIUM, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", *args, str(url)], capture_output=True, text=True,
                          timeout=timeout)
