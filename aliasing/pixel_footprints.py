"""One pixel's footprint and what every filter makes of it: the numbers the 3D views draw
(`aliasing.report.views` only draws them), computed here without VTK.

- `pixel_footprints` / `pixel_footprint`: the exact back-projection of pixel squares onto the
  surface (the plane of each pixel-centre triangle): four world-space corners (a quadrilateral
  under perspective) and their (u, v), through the same projective map the rasterizer and the
  reference use (`aliasing.footprint.apply_map`, `aliasing.raster.projective`).
- `footprint`: one pixel's footprint and what every filter makes of it: each registered filter
  with a ``view`` in its descriptor returns its `aliasing.footprint.FootprintShape` from its own
  code (nothing here names a filter).
- `colour_values`: per pixel the MIP level of detail (the rule `aliasing.filters.lod` states, as
  the default MIP filter uses it) or log2 of the footprint's anisotropy, for colouring.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from aliasing.errors import ViewError
from aliasing.filters import DEFAULT_MIP, FilterOptions, descriptors
from aliasing.filters.lod import anisotropy, lod
from aliasing.footprint import FootprintShape, global_triangles
from aliasing.raster import rasterize
from aliasing.raster.projective import object_offsets, projective_maps

__all__ = ["pixel_footprints", "pixel_footprint", "footprint", "Footprint", "colour_values", "COLOUR_BY", "colour_title", "view_filters"]

COLOUR_BY = ("lod", "anisotropy")


def colour_title(colour_by: str) -> str:
    """The name of a `COLOUR_BY` quantity in titles and colour bars."""
    return f"{DEFAULT_MIP} LOD" if colour_by == "lod" else "log2 anisotropy"


def view_filters() -> list:
    """The registered filters that draw a footprint panel (a ``view`` in their descriptor), in order."""
    return [d for d in descriptors().values() if d.view is not None]


def _fragments(scene):
    meshes = [o.mesh for o in scene.objects]
    return meshes, rasterize(meshes, scene.camera)


def _check_pixels(cam, frags, pixels):
    for col, row in pixels:
        if not (0 <= col < cam.width and 0 <= row < cam.height):
            raise ViewError(f"--pixel {col},{row} is outside the {cam.width}x{cam.height} image")
        if not frags.mask[row, col]:
            raise ViewError(f"pixel {col},{row} shows no object (background); pick a pixel on the surface")


def _check_colour_by(colour_by):
    if colour_by not in COLOUR_BY:
        raise ViewError(f"--colour-by must be one of {', '.join(COLOUR_BY)}, got {colour_by!r}")


def pixel_footprints(scene, pixels, frags=None, maps=None):
    """World corners (N, 4, 3) and uv corners (N, 4, 2) of the pixel squares ``pixels`` ((col, row)
    pairs), corners in the order (c, r), (c+1, r), (c+1, r+1), (c, r+1), each on the plane of its
    pixel-centre triangle: the camera ray through each corner meets that plane, and (u, v) is the
    triangle's projective map (U, V, W) = M (x, y, 1) there."""
    cam = scene.camera
    meshes = [o.mesh for o in scene.objects]
    if frags is None:
        frags = rasterize(meshes, cam)
    pix = np.asarray(pixels, dtype=np.int64).reshape(-1, 2)
    _check_pixels(cam, frags, pix)
    cols, rows = pix[:, 0], pix[:, 1]
    obj = frags.object_id[rows, cols]
    tid = frags.triangle_id[rows, cols]
    p = np.empty((len(pix), 3, 3))
    for k in np.unique(obj):
        sel = obj == k
        p[sel] = cam.to_camera(meshes[k].positions[meshes[k].triangles[tid[sel]]].reshape(-1, 3)).reshape(-1, 3, 3)
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    xs = cols[:, None] + np.array([0.0, 1.0, 1.0, 0.0])
    ys = rows[:, None] + np.array([0.0, 0.0, 1.0, 1.0])
    o, d = cam.pixel_ray(xs, ys)  # (N, 4, 3)
    t = np.einsum("nkj,nj->nk", p[:, None, 0] - o, n) / np.einsum("nkj,nj->nk", d, n)
    corners = cam.to_world((o + t[..., None] * d).reshape(-1, 3)).reshape(-1, 4, 3)
    maps = projective_maps(meshes, cam) if maps is None else maps
    m = maps[global_triangles(True, obj, tid, object_offsets(meshes))]  # (N, 3, 3)
    hom = np.einsum("nij,nkj->nki", m, np.stack([xs, ys, np.ones_like(xs)], -1))
    return corners, hom[..., :2] / hom[..., 2:3]


def pixel_footprint(scene, col: int, row: int, frags=None, maps=None):
    """World corners (4, 3) and uv corners (4, 2) of pixel (col, row)'s square (`pixel_footprints`)."""
    corners, uv = pixel_footprints(scene, [(col, row)], frags, maps)
    return corners[0], uv[0]


def _only(shape, col, row):
    m = np.zeros(shape, bool)
    m[row, col] = True
    return m


@dataclass
class Footprint:
    """One pixel's footprint and each filter's approximation of it, in base-level texels.

    ``centre`` is the pixel-centre lookup (u W, v H); ``corners`` the footprint's world corners,
    ``quad`` its exact corners in texels; ``jacobian`` J (texels per pixel); ``lod`` the MIP level
    of detail (`aliasing.filters.lod`, clamped to the pyramid) and ``anisotropy`` P_max / P_min;
    ``shapes`` each viewing filter's `FootprintShape` by filter name.
    """

    col: int
    row: int
    texture: object
    centre: np.ndarray
    corners: np.ndarray
    quad: np.ndarray
    jacobian: np.ndarray
    lod: float
    anisotropy: float
    shapes: dict
    options: FilterOptions = field(default_factory=FilterOptions)

    def colour_value(self, colour_by: str) -> float:
        return self.lod if colour_by == "lod" else math.log2(max(self.anisotropy, 1.0))


def _lod_values(tex, jac, options, colour_by):
    if colour_by == "lod":
        return np.minimum(lod(jac, options), tex.mip(options.linear_light).n_levels - 1)
    return np.log2(np.clip(anisotropy(jac, options), 1.0, 1e6))


def footprint(scene, col: int, row: int, frags=None, options=None, maps=None) -> Footprint:
    """The `Footprint` of pixel (col, row), with each filter's shape from the filter itself
    (``frags`` and ``maps``, the projective maps, are computed when not given)."""
    options = options or scene.render.options
    if frags is None:
        frags = _fragments(scene)[1]
    corners, uvc = pixel_footprint(scene, col, row, frags, maps)
    tex = scene.textures[scene.objects[frags.object_id[row, col]].texture]
    w, h = tex.width, tex.height
    j = frags.texel_jacobian(w, h, where=_only(frags.mask.shape, col, row))
    uv = frags.uv[row, col][None].astype(np.float64)
    shapes = {}
    for desc in view_filters():
        shape = desc.view(tex, uv, j, options.for_filter(desc, strict=False))  # its own options' defaults where unset
        if not isinstance(shape, FootprintShape):
            raise ViewError(f"filter {desc.name!r}: view() must return an aliasing.footprint.FootprintShape, got {type(shape).__name__}")
        shapes[desc.name] = shape
    return Footprint(col, row, tex, uv[0] * [w, h], corners, uvc * [w, h], j[0], float(_lod_values(tex, j, options, "lod")[0]),
                     float(anisotropy(j, options)[0]), shapes, options)


def colour_values(scene, frags, pixels, colour_by: str, options=None) -> np.ndarray:
    """Per pixel: the MIP level of detail (``"lod"``) or log2 of the footprint's anisotropy."""
    _check_colour_by(colour_by)
    options = options or scene.render.options
    pix = np.asarray(pixels, dtype=np.int64).reshape(-1, 2)
    out = np.empty(len(pix))
    obj = frags.object_id[pix[:, 1], pix[:, 0]]
    for k in np.unique(obj):
        sel = np.flatnonzero(obj == k)
        tex = scene.textures[scene.objects[k].texture]
        where = np.zeros(frags.mask.shape, bool)
        where[pix[sel, 1], pix[sel, 0]] = True
        jac = frags.texel_jacobian(tex.width, tex.height, where=where)
        v = _lod_values(tex, jac, options, colour_by)
        # the Jacobians come in the mask's row-major order, one per distinct pixel: map back
        flat = pix[sel, 1] * frags.mask.shape[1] + pix[sel, 0]
        uniq = np.unique(flat)
        out[sel] = v[np.searchsorted(uniq, flat)]
    return out
