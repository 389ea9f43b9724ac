"""3D views of sampling footprints (pyvista): where a pixel's footprint lands on the surface, and
how each filter approximates it in texture space.

- `pixel_footprint`: the exact back-projection of a pixel square onto the surface (the plane of the
  pixel-centre triangle): four world-space corners (a quadrilateral under perspective) and their
  (u, v).
- `world_view`: the textured scene, the camera and its frustum, and the footprints of chosen
  pixels drawn on the surface, coloured by trilinear LOD.
- `texture_view`: for one pixel, side by side in texel units: the exact footprint and the Jacobian
  parallelogram and ellipse; the square a MIP level stands for (trilinear); the RIP rectangle; the
  anisotropic probes; the EWA ellipse with its Gaussian weights.
"""

from __future__ import annotations

import numpy as np

from aliasing.errors import AliasingError
from aliasing.filters import FilterOptions
from aliasing.filters.aniso import probe_setup
from aliasing.filters.lod import LOD_RULE_CODES, lambda_of, rho_of
from aliasing.raster import rasterize
from aliasing.raster.projective import object_offsets, projective_maps
from aliasing.texture.colour_space import encode

__all__ = ["pixel_footprint", "world_view", "texture_view", "ViewError"]


class ViewError(AliasingError, ValueError):
    """A view cannot be made as asked (pixel outside the image or not on any object)."""


def _fragments(scene):
    meshes = [o.mesh for o in scene.objects]
    return meshes, rasterize(meshes, scene.camera)


def pixel_footprint(scene, col: int, row: int, frags=None):
    """World corners (4, 3) and uv corners (4, 2) of pixel (col, row)'s square, corners in the
    order (c, r), (c+1, r), (c+1, r+1), (c, r+1), on the plane of the pixel-centre triangle."""
    cam = scene.camera
    if not (0 <= col < cam.width and 0 <= row < cam.height):
        raise ViewError(f"--pixel {col},{row} is outside the {cam.width}x{cam.height} image")
    meshes, frags = (None, frags) if frags is not None else _fragments(scene)
    meshes = meshes or [o.mesh for o in scene.objects]
    if not frags.mask[row, col]:
        raise ViewError(f"pixel {col},{row} shows no object (background); pick a pixel on the surface")
    obj = frags.object_id[row, col]
    tri = meshes[obj].triangles[frags.triangle_id[row, col]]
    p = cam.to_camera(meshes[obj].positions[tri])
    n = np.cross(p[1] - p[0], p[2] - p[0])
    xs = np.array([col, col + 1, col + 1, col], float)
    ys = np.array([row, row, row + 1, row + 1], float)
    o, d = cam.pixel_ray(xs, ys)
    t = ((p[0] - o) @ n) / (d @ n)
    corners_cam = o + t[:, None] * d
    maps = projective_maps(meshes, cam)
    m = maps[object_offsets(meshes)[obj] + frags.triangle_id[row, col]]
    w = m[2, 0] * xs + m[2, 1] * ys + m[2, 2]
    uv = np.stack([(m[0, 0] * xs + m[0, 1] * ys + m[0, 2]) / w, (m[1, 0] * xs + m[1, 1] * ys + m[1, 2]) / w], 1)
    return cam.to_world(corners_cam), uv


def _pv():
    import pyvista as pv

    return pv


def _texture_image(tex):
    rgb = tex.linear[..., :3] if tex.channels >= 3 else np.repeat(tex.linear[..., :1], 3, axis=2)
    return (np.clip(encode(np.clip(rgb, 0, 1), "srgb"), 0, 1) * 255).astype(np.uint8)


def world_view(scene, pixels, *, off_screen=False, window_size=(1000, 800), grid: int = 0):
    """A pyvista Plotter: the textured objects, the camera frustum and the footprints of ``pixels``
    (a list of (col, row)) or of a ``grid`` x ``grid`` spread of pixels, coloured by LOD."""
    pv = _pv()
    cam = scene.camera
    meshes, frags = _fragments(scene)
    if grid:
        rr, cc = np.nonzero(frags.mask)
        pick = np.linspace(0, len(rr) - 1, grid * grid).astype(int) if len(rr) else []
        pixels = list(pixels) + [(int(cc[i]), int(rr[i])) for i in pick]
    pl = pv.Plotter(off_screen=off_screen, window_size=window_size)
    for o in scene.objects:
        m = o.mesh
        faces = np.hstack([np.full((m.n_triangles, 1), 3), m.triangles]).ravel()
        poly = pv.PolyData(m.positions, faces)
        poly.active_texture_coordinates = np.stack([m.uv[:, 0], 1.0 - m.uv[:, 1]], 1)  # VTK's t runs upwards
        tex = scene.textures[o.texture]
        vt = pv.Texture(_texture_image(tex)[::-1])
        vt.repeat = True
        pl.add_mesh(poly, texture=vt, show_edges=False)
    # the camera and its frustum (to the plane at the median depth of the visible surface)
    zs = frags.z[frags.mask] if frags.mask.any() else np.array([cam.near * 10])
    depth = float(np.median(zs))
    xs = np.array([0, cam.width, cam.width, 0], float)
    ys = np.array([0, 0, cam.height, cam.height], float)
    o, d = cam.pixel_ray(xs, ys)
    far = cam.to_world(o + d * (depth / d[:, 2:3]))
    eye = np.asarray(cam.position)
    for k in range(4):
        pl.add_mesh(pv.Line(eye, far[k]), color="#555555", line_width=1)
        pl.add_mesh(pv.Line(far[k], far[(k + 1) % 4]), color="#555555", line_width=1)
    pl.add_mesh(pv.Sphere(radius=0.02 * depth, center=eye), color="#D55E00")
    # footprints, lifted a hair along the view ray so they draw over the surface
    opts = FilterOptions()
    polys, lods = [], []
    for col, row in pixels:
        corners, _ = pixel_footprint(scene, col, row, frags)
        corners = corners + (eye - corners) * 1e-3
        polys.append(corners)
        j = frags.texel_jacobian(scene.textures[scene.objects[frags.object_id[row, col]].texture].width,
                                 scene.textures[scene.objects[frags.object_id[row, col]].texture].height,
                                 where=_only(frags.mask.shape, col, row))[0]
        lods.append(lambda_of(rho_of(j[0, 0], j[0, 1], j[1, 0], j[1, 1], LOD_RULE_CODES[opts.lod_rule], 1.0), 0.0, -100.0, 100.0))
    if polys:
        pts = np.concatenate(polys)
        faces = np.hstack([[4, 4 * k, 4 * k + 1, 4 * k + 2, 4 * k + 3] for k in range(len(polys))])
        fp = pv.PolyData(pts, faces)
        fp.cell_data["LOD"] = np.asarray(lods)
        pl.add_mesh(fp, scalars="LOD", cmap="viridis", show_edges=True, edge_color="black", line_width=2,
                    scalar_bar_args={"title": "trilinear LOD"})
    # look from behind and above the camera at the footprints (or the frustum's far face)
    focus = np.concatenate(polys).mean(axis=0) if polys else far.mean(axis=0)
    reach = np.linalg.norm(focus - eye)
    view_eye = eye - np.asarray(cam.forward) * 0.35 * reach + np.asarray(cam.true_up) * 0.45 * reach + np.asarray(cam.right) * 0.25 * reach
    pl.camera_position = [tuple(view_eye), tuple(focus), tuple(cam.true_up)]
    return pl


def _only(shape, col, row):
    m = np.zeros(shape, bool)
    m[row, col] = True
    return m


def _polyline(pv, pts, closed=True):
    pts = np.column_stack([pts, np.zeros(len(pts))])
    n = len(pts) + (1 if closed else 0)
    return pv.PolyData(pts, lines=np.hstack([[n], list(range(len(pts))) + ([0] if closed else [])]))


def texture_view(scene, col: int, row: int, *, off_screen=False, window_size=(1500, 420), options=None):
    """A pyvista Plotter with five panels in texel units around pixel (col, row)'s footprint."""
    pv = _pv()
    options = options or FilterOptions()
    meshes, frags = _fragments(scene)
    corners, uvc = pixel_footprint(scene, col, row, frags)
    tex = scene.textures[scene.objects[frags.object_id[row, col]].texture]
    w, h = tex.width, tex.height
    j = frags.texel_jacobian(w, h, where=_only(frags.mask.shape, col, row))[0]
    c = frags.uv[row, col] * [w, h]
    quad = uvc * [w, h]
    ex, ey = j[:, 0], j[:, 1]
    para = np.array([c - 0.5 * ex - 0.5 * ey, c + 0.5 * ex - 0.5 * ey, c + 0.5 * ex + 0.5 * ey, c - 0.5 * ex + 0.5 * ey])
    ang = np.linspace(0, 2 * np.pi, 65)[:-1]
    ellipse = c + 0.5 * (np.outer(np.cos(ang), ex) + np.outer(np.sin(ang), ey))
    rho = rho_of(j[0, 0], j[0, 1], j[1, 0], j[1, 1], LOD_RULE_CODES[options.lod_rule], 1.0)
    lam = max(lambda_of(rho, options.lod_bias, options.min_lod, options.max_lod), 0.0)
    side = 2.0 ** lam
    square = c + side * np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]])
    ru, rv = abs(j[0, 0]) + abs(j[0, 1]), abs(j[1, 0]) + abs(j[1, 1])
    lu, lv = max(np.log2(max(ru, 1e-300)), 0.0), max(np.log2(max(rv, 1e-300)), 0.0)
    rect = c + np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]]) * [2.0**lu, 2.0**lv]
    n, pmax, _, ax, ay = probe_setup(j[0, 0], j[0, 1], j[1, 0], j[1, 1], LOD_RULE_CODES[options.lod_rule], options.max_aniso)
    probes = np.array([c + ((k + 0.5) / n - 0.5) * np.array([ax, ay]) for k in range(n)])
    extent = max(np.ptp(np.vstack([quad, para, square, rect]), axis=0).max(), 4.0) * 0.75
    lo = np.floor(c - extent).astype(int)
    hi = np.ceil(c + extent).astype(int)
    # EWA weights on the texel centres inside the (unit-radius padded) ellipse, base-level texels
    jj = np.linalg.inv(j @ j.T + np.eye(2) * 1e-12 + np.eye(2))
    gx, gy = np.meshgrid(np.arange(lo[0], hi[0]) + 0.5, np.arange(lo[1], hi[1]) + 0.5)
    dd = np.stack([gx.ravel() - c[0], gy.ravel() - c[1]], 1)
    r2 = np.einsum("ni,ij,nj->n", dd, jj, dd) * 4
    inside = r2 < 1
    weights = np.exp(-2 * r2[inside]) - np.exp(-2)

    def texel_grid():
        grid = pv.ImageData(dimensions=(hi[0] - lo[0] + 1, hi[1] - lo[1] + 1, 1), origin=(lo[0], lo[1], 0))
        ii, kk = np.meshgrid(np.arange(lo[0], hi[0]), np.arange(lo[1], hi[1]))
        from aliasing.filters import get_filter

        uvs = np.stack([(ii.ravel() + 0.5) / w, (kk.ravel() + 0.5) / h], 1)
        grid.cell_data["texel"] = get_filter("point")(tex, uvs, None)[:, 0]
        return grid

    panels = [("exact footprint, J parallelogram and ellipse", [(quad, "#D55E00", 4), (para, "#0072B2", 2), (ellipse, "#009E73", 2)]),
              (f"MIP square: trilinear level {lam:.2f}", [(quad, "#D55E00", 2), (square, "#0072B2", 4)]),
              (f"RIP rectangle: levels ({lu:.2f}, {lv:.2f})", [(quad, "#D55E00", 2), (rect, "#0072B2", 4)]),
              (f"aniso: {n} probes", [(quad, "#D55E00", 2)]),
              ("EWA ellipse and weights", [(quad, "#D55E00", 2), (ellipse, "#009E73", 2)])]
    pl = pv.Plotter(shape=(1, len(panels)), off_screen=off_screen, window_size=window_size, border=False)
    for k, (title, curves) in enumerate(panels):
        pl.subplot(0, k)
        pl.add_mesh(texel_grid(), scalars="texel", cmap="gray", show_edges=True, edge_color="#bbbbbb", show_scalar_bar=False,
                    opacity=0.6)
        for pts, colour, width in curves:
            pl.add_mesh(_polyline(pv, pts), color=colour, line_width=width)
        if k == 3:
            pl.add_mesh(pv.PolyData(np.column_stack([probes, np.zeros(len(probes))])), color="#CC79A7", point_size=12,
                        render_points_as_spheres=True)
        if k == 4 and inside.any():
            ew = pv.PolyData(np.column_stack([dd[inside] + c, np.full(inside.sum(), 0.01)]))
            ew.point_data["weight"] = weights
            pl.add_mesh(ew, scalars="weight", cmap="viridis", point_size=9, render_points_as_spheres=True, show_scalar_bar=False)
        pl.add_text(title, font_size=9)
        pl.view_xy()
        pl.camera.up = (0, -1, 0)  # v (rows) grows downwards, like the image
    return pl
