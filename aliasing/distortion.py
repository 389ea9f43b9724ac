"""Per-mapping distortion statistics: how much each procedural mapping stretches the texture (the
anisotropy of the per-pixel Jacobian) against each filter's error on it.

For each shape (cylinder, cube, sphere with their procedural coordinates, seen by one camera) the
frame is rasterized once, the reference rendered once, and every filter measured against it:
rows of shape, filter, the median and 90th percentile of the anisotropy sigma_max / sigma_min of J
over covered pixels, the share of pixels with anisotropy above 2, the RMS error and the aliasing
error. `aliasing mappings STUDY.toml` runs it (``studies/mappings.toml``).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np

from aliasing.camera import Camera
from aliasing.errors import AliasingError, suggest
from aliasing.filters import FilterOptions, filter_names
from aliasing.footprint import singular_values_of
from aliasing.geometry import mappings
from aliasing.metrics import aliasing_error, rmse, undersampled_mask
from aliasing.raster import rasterize
from aliasing.render import render
from aliasing.scene import RenderSettings, Scene, SceneObject
from aliasing.texture import checkerboard

__all__ = ["mapping_statistics", "anisotropy", "load_mapping_study", "SHAPES"]

SHAPES = {"cylinder": lambda: mappings.cylinder(128, 8, 1.0, 2.0).transformed(np.eye(3), (0, -1.0, 0)),
          "sphere": lambda: mappings.sphere(128, 64, 1.0), "cube": lambda: mappings.cube(16, 1.6)}


def anisotropy(jac: np.ndarray) -> np.ndarray:
    """sigma_max / sigma_min of each Jacobian (N, 2, 2); inf where J is singular."""
    s = singular_values_of(jac)  # aliasing.footprint: one definition of J's singular values
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(s[:, 1] > 0, s[:, 0] / s[:, 1], np.inf)


def mapping_statistics(shapes=("cylinder", "cube", "sphere"), filters=None, *, resolution: int = 192, texture_size: int = 256, checks: int = 16, camera_distance: float = 3.5):
    """A DataFrame, one row per (shape, filter); see the module docstring. ``filters``: default
    every registered filter."""
    import pandas as pd

    valid = filter_names()
    filters = valid if filters is None else filters

    for s in shapes:
        if s not in SHAPES:
            raise AliasingError(f"unknown shape {s!r}{suggest(s, SHAPES)}; valid: {', '.join(SHAPES)}")
    for f in filters:
        if f not in valid:
            raise AliasingError(f"unknown filter {f!r}{suggest(f, valid)}; valid filters: {', '.join(valid)}")
    # looking down at the shapes from above the equator, so the cube shows three faces
    eye = camera_distance * np.array([0.55, 0.45, 0.70]) / np.linalg.norm([0.55, 0.45, 0.70])
    cam = Camera(position=tuple(eye), target=(0, 0, 0), width=resolution, height=resolution, fov_y=45)
    tex = checkerboard(texture_size, checks)
    rows = []
    for name in shapes:
        mesh = SHAPES[name]()
        scene = Scene(cam, {"checker": tex}, [SceneObject(mesh, "checker", {"type": name})], RenderSettings(background=(0.0, 0.0, 0.0)))
        frags = rasterize([mesh], cam)
        ref = render(scene, filter_name="reference", fragments=frags).image
        jac = frags.texel_jacobian(tex.width, tex.height)
        an = anisotropy(jac)
        fin = an[np.isfinite(an)]
        under = undersampled_mask(frags.duv, (checks, checks), frags.mask)
        for f in filters:
            img = render(scene, filter_name=f, options=FilterOptions(), fragments=frags).image
            rows.append({"shape": name, "filter": f, "pixels": int(frags.mask.sum()), "undersampled_px": int(under.sum()),
                         "anisotropy_median": float(np.median(fin)), "anisotropy_p90": float(np.percentile(fin, 90)),
                         "share_anisotropy_gt_2": float(np.mean(fin > 2)), "rmse": rmse(img, ref, frags.mask),
                         "aliasing_error": aliasing_error(img, ref, under)})
    return pd.DataFrame(rows)


def load_mapping_study(path) -> dict:
    """Keyword arguments of `mapping_statistics` from a TOML file (keys: shapes, filters,
    resolution, texture_size, checks, camera_distance)."""
    p = Path(path)
    if not p.is_file():
        raise AliasingError(f"mapping study {str(p)!r} does not exist")
    try:
        data = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as e:
        raise AliasingError(f"{p}: malformed TOML: {e}") from None
    allowed = ("shapes", "filters", "resolution", "texture_size", "checks", "camera_distance")
    for k in data:
        if k not in allowed:
            raise AliasingError(f"{p}: {k} is not a known key{suggest(k, allowed)}; valid: {', '.join(allowed)}")
    return data
