"""3D views of sampling footprints (pyvista): where a pixel's footprint lands on the surface, and
how each filter approximates it in texture space. The numbers come from
`aliasing.pixel_footprints` (computed there, without VTK); this module only draws them.

- `FootprintViews`: one pyvista window. Top row: the rendered image (click a pixel to select
  it), the scene (camera, frustum, the chosen pixels' rays and footprints coloured by LOD or
  anisotropy) and a close-up of the surface around the selected footprint with its neighbours'
  footprints (the pixel lattice on the surface). Bottom row, in texel units of the level each
  filter reads: the exact footprint with its Jacobian parallelogram and ellipse, then one panel
  per filter whose descriptor has a ``view`` (the built-in ones: the square a MIP level stands
  for, the RIP rectangle, the anisotropic probes, the EWA ellipse with its weights), drawn from
  the `aliasing.footprint.FootprintShape` it returns: this module names no filter.
  It renders on screen, off screen (`screenshot`) or to an interactive vtk.js page
  (`export_html`, through trame-pyvista), which the report embeds.
- the report's views render in a child process (`aliasing.report.views_job`); the page's HTML
  titles are overlaid by `aliasing.report.views_html`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from aliasing.atomic import atomic_path
from aliasing.report.views_html import add_titles as _add_titles
from aliasing.errors import MissingComponentError, ViewError
from aliasing.footprint import UNIT_SQUARE
from aliasing.pixel_footprints import (COLOUR_BY, Footprint, _check_colour_by, _check_pixels, _fragments, colour_title, colour_values,
                                       footprint, pixel_footprint, pixel_footprints, view_filters)
from aliasing.raster.projective import projective_maps
from aliasing.texture.colour_space import encode
from aliasing.texture.wrap import wrap_index

__all__ = ["pixel_footprints", "pixel_footprint", "footprint", "Footprint", "FootprintViews", "ViewError", "COLOUR_BY"]

# Okabe-Ito colours (as the report's figures)
ORANGE, BLUE, GREEN, PINK, SKY, YELLOW = "#D55E00", "#0072B2", "#009E73", "#CC79A7", "#56B4E9", "#F0E442"
MAX_GRID_CELLS = 96  # texel-grid cells per side in a texture panel; coarser levels are shown beyond
#: How each `aliasing.footprint.CURVE_STYLES` / `POINT_STYLES` entry is drawn: (colour, line width / point size).
CURVE_LOOK = {"region": (BLUE, 4), "probe": (SKY, 1), "ellipse": (GREEN, 3), "ellipse_next": (YELLOW, 2)}
POINT_LOOK = {"probe": (PINK, 12), "weighted": ("viridis", 9)}


def _pv():
    from aliasing.components import require

    require("views")
    import pyvista as pv

    return pv


def _srgb8(rgb):
    return (np.clip(encode(np.clip(rgb, 0, 1), "srgb"), 0, 1) * 255 + 0.5).astype(np.uint8)


def _texture_image(tex):
    rgb = tex.linear[..., :3] if tex.channels >= 3 else np.repeat(tex.linear[..., :1], 3, axis=2)
    return _srgb8(rgb)


def _polyline(pv, pts, closed=True, z=0.0):
    pts = np.asarray(pts, float)
    pts = np.column_stack([pts, np.full(len(pts), z)]) if pts.shape[1] == 2 else pts
    n = len(pts) + (1 if closed else 0)
    return pv.PolyData(pts, lines=np.hstack([[n], list(range(len(pts))) + ([0] if closed else [])]))


def _quads(pv, quads):
    """PolyData of closed quadrilaterals (N, 4, 3) as faces."""
    quads = np.asarray(quads, float)
    faces = np.hstack([[4, 4 * k, 4 * k + 1, 4 * k + 2, 4 * k + 3] for k in range(len(quads))])
    return pv.PolyData(quads.reshape(-1, 3), faces)


def _level_grid(pv, fp: Footprint, level_uv, lo, hi):
    """The texel grid of MIP level (l, l) or RIP level (lu, lv) over [lo, hi] (base texels), as
    cells of the level's own size holding its texels (sRGB grey for display)."""
    tex, opts = fp.texture, fp.options
    lu, lv = level_uv
    arr = tex.mip(opts.linear_light).level(lu) if lu == lv else tex.rip(opts.linear_light).level(lu, lv)
    lh, lw = arr.shape[:2]
    sx, sy = tex.width / lw, tex.height / lh
    i0, i1 = int(math.floor(lo[0] / sx)), int(math.ceil(hi[0] / sx))
    j0, j1 = int(math.floor(lo[1] / sy)), int(math.ceil(hi[1] / sy))
    ii = np.array([wrap_index(i, lw, tex.wrap_code) for i in range(i0, i1)])
    jj = np.array([wrap_index(j, lh, tex.wrap_code) for j in range(j0, j1)])
    vals = arr[np.maximum(jj, 0)][:, np.maximum(ii, 0), 0].astype(np.float64)
    vals[jj < 0, :] = tex.border_linear[0]
    vals[:, ii < 0] = tex.border_linear[0]
    grid = pv.ImageData(dimensions=(i1 - i0 + 1, j1 - j0 + 1, 1), spacing=(sx, sy, 1), origin=(i0 * sx, j0 * sy, 0))
    grid.cell_data["texel"] = _srgb8(vals).ravel() / 255.0
    return grid


def _title(pl, text, name, titles):
    """A title at the top left of the current panel, at a size fixed by the window's width (corner
    annotations shrink long text until it vanishes in small panels), on a light box so it reads
    over any picture; ``titles`` records it by viewport for the vtk.js page, which drops 2D text."""
    size = int(np.clip(pl.window_size[0] / 5 / 34, 6, 12))
    actor = pl.add_text(text, position=(0.01, 0.985), viewport=True, font_size=size, name=name)
    titles[tuple(pl.renderer.GetViewport())] = text
    prop = actor.GetTextProperty()
    prop.SetVerticalJustificationToTop()
    prop.SetBackgroundColor(1.0, 1.0, 1.0)
    prop.SetBackgroundOpacity(0.75)
    return actor


def _grid_level(extent, base=0.0):
    """The coarsest level (at least ``base``) whose texels keep the grid within MAX_GRID_CELLS."""
    return max(int(math.floor(base)), int(math.ceil(math.log2(max(extent / MAX_GRID_CELLS, 1.0)))))


class FootprintViews:
    """All footprint views of a scene in one pyvista `Plotter` (see the module docstring).

    ``pixels`` are (col, row) pairs (the first is selected), ``grid`` adds a grid x grid spread of
    covered pixels to the scene view, ``colour_by`` is ``"lod"`` or ``"anisotropy"``,
    ``neighbours`` the half-width of the pixel lattice in the close-up. ``select(col, row)``
    changes the selected pixel; clicking a pixel of the image panel calls it, and so do the keys
    n and b (next and back through ``pixels``); then ``on_select(footprint)`` if given.
    """

    FOOTPRINT_PANEL = "footprint, J parallelogram, ellipse"

    def __init__(self, scene, pixels=(), *, grid: int = 0, colour_by: str = "lod", neighbours: int = 3, options=None,
                 off_screen: bool = False, window_size=(1800, 1000), image=None, on_select=None):
        pv = _pv()
        self.on_select = on_select
        self.pv, self.scene = pv, scene
        self.options = options or scene.render.options
        self.colour_by = colour_by
        _check_colour_by(colour_by)
        if isinstance(grid, bool) or not isinstance(grid, (int, np.integer)) or not 0 <= grid <= 64:
            raise ViewError(f"--grid must be a whole number in 0..64, got {grid!r}")
        if isinstance(neighbours, bool) or not isinstance(neighbours, (int, np.integer)) or not 0 <= neighbours <= 16:
            raise ViewError(f"neighbours must be a whole number in 0..16, got {neighbours!r}")
        self.neighbours = int(neighbours)
        self.meshes, self.frags = _fragments(scene)
        self.maps = projective_maps(self.meshes, scene.camera)
        cam = scene.camera
        pixels = [(int(c), int(r)) for c, r in pixels]
        _check_pixels(cam, self.frags, pixels)
        if not pixels:
            pixels = [self.default_pixel(scene, self.frags)]
        if grid:
            rr, cc = np.nonzero(self.frags.mask)
            pick = np.unique(np.linspace(0, len(rr) - 1, grid * grid).astype(int))
            pixels += [(int(cc[i]), int(rr[i])) for i in pick]
        self.pixels = pixels
        self.image = image if image is not None else self._render_image()
        self.selected = None
        self._titles = {}  # viewport -> title text
        self._closeup_objects = False
        self.view_filters = [d.name for d in view_filters()]
        # bottom row: the footprint, then one panel per viewing filter; top row: the image, then
        # the scene and the close-up sharing the other columns
        cols = max(1 + len(self.view_filters), 3)
        half = cols // 2
        self._closeup_col = half + 1
        pl = pv.Plotter(shape=(2, cols), groups=[(0, list(range(1, half + 1))), (0, list(range(half + 1, cols)))],
                        off_screen=off_screen, window_size=window_size, border=False)
        self.plotter = pl
        self._draw_image()
        self._draw_scene()
        self.select(*pixels[0])
        pl.subplot(0, 0)
        pl.enable_point_picking(self._on_pick, use_picker=True, picker="cell", left_clicking=True, show_point=False,
                                show_message=False)
        # n / b step through the pixels given (and the grid's), in the order given
        pl.add_key_event("n", lambda: self._step(+1))
        pl.add_key_event("b", lambda: self._step(-1))  # not p: VTK picks on p

    # -- choices ---------------------------------------------------------------------------
    @staticmethod
    def default_pixel(scene, frags=None, lod: float = 2.5):
        """The covered pixel of the centre column whose trilinear LOD is nearest ``lod`` (a
        footprint a few texels across, where the filters differ visibly and the texel grid stays
        readable), or the covered pixel nearest the image centre."""
        frags = frags if frags is not None else _fragments(scene)[1]
        cam = scene.camera
        col = cam.width // 2
        rows = np.nonzero(frags.mask[:, col])[0]
        if len(rows):
            v = colour_values(scene, frags, [(col, r) for r in rows], "lod")
            return col, int(rows[np.argmin(np.abs(v - lod))])
        rr, cc = np.nonzero(frags.mask)
        if not len(rr):
            raise ViewError("the scene shows no object: nothing to view")
        k = np.argmin((rr - cam.height / 2) ** 2 + (cc - cam.width / 2) ** 2)
        return int(cc[k]), int(rr[k])

    def _render_image(self):
        """The scene's frame with its own filter (the reference too), from the views' fragments."""
        from aliasing.render import render

        return render(self.scene, options=self.options, fragments=self.frags).image

    # -- top row ---------------------------------------------------------------------------
    def _draw_image(self):
        pv, pl, cam = self.pv, self.plotter, self.scene.camera
        pl.subplot(0, 0)
        img = pv.ImageData(dimensions=(cam.width + 1, cam.height + 1, 1), origin=(0, -cam.height, 0))
        img.cell_data["rgb"] = _srgb8(self.image[::-1]).reshape(-1, 3)  # cell rows run upwards (y = -row)
        pl.add_mesh(img, scalars="rgb", rgb=True, pickable=True, lighting=False)
        _title(pl, f"image ({self.scene.render.filter}): click a pixel", "image_title", self._titles)
        pl.view_xy()
        pl.enable_parallel_projection()
        pl.camera.parallel_scale = cam.height / 2 * 1.02

    def _draw_objects(self):
        pv, pl = self.pv, self.plotter
        for o in self.scene.objects:
            m = o.mesh
            faces = np.hstack([np.full((m.n_triangles, 1), 3), m.triangles]).ravel()
            poly = pv.PolyData(m.positions.copy(), faces)  # (VTK would share, and may write, the mesh's read-only array)
            poly.active_texture_coordinates = np.stack([m.uv[:, 0], 1.0 - m.uv[:, 1]], 1)  # VTK's t runs upwards
            vt = pv.Texture(_texture_image(self.scene.textures[o.texture])[::-1])
            vt.repeat = True
            pl.add_mesh(poly, texture=vt, show_edges=False, pickable=False, ambient=0.35)

    def _draw_scene(self):
        pv, pl, cam = self.pv, self.plotter, self.scene.camera
        pl.subplot(0, 1)
        self._draw_objects()
        corners, _ = pixel_footprints(self.scene, self.pixels, self.frags, self.maps)
        centres = corners.mean(axis=1)
        eye = np.asarray(cam.position, float)
        depth = float(np.max(cam.to_camera(centres)[:, 2])) * 1.05
        xs = np.array([0, cam.width, cam.width, 0], float)
        ys = np.array([0, 0, cam.height, cam.height], float)
        o, d = cam.pixel_ray(xs, ys)
        far = cam.to_world(o + d * (depth / d[:, 2:3]))
        frustum = np.vstack([eye, far])
        lines = np.hstack([[2, 0, k + 1] for k in range(4)] + [[2, k + 1, (k + 1) % 4 + 1] for k in range(4)])
        pl.add_mesh(pv.PolyData(frustum, lines=lines), color="#555555", line_width=1, pickable=False)
        reach = float(np.linalg.norm(centres - eye, axis=1).max())
        pl.add_mesh(pv.Sphere(radius=0.02 * reach, center=eye), color=ORANGE, pickable=False)
        vals = colour_values(self.scene, self.frags, self.pixels, self.colour_by, self.options)
        rays = pv.PolyData(np.vstack([eye, centres]), lines=np.hstack([[2, 0, k + 1] for k in range(len(centres))]))
        rays.cell_data[self._bar_title()] = vals
        clim = (float(vals.min()), float(vals.max()) + 1e-9)
        pl.add_mesh(rays, scalars=self._bar_title(), cmap="viridis", clim=clim, line_width=2, pickable=False, show_scalar_bar=len(vals) > 1,
                    scalar_bar_args={"title": self._bar_title(), "vertical": True, "position_x": 0.9, "position_y": 0.2,
                                     "height": 0.6, "width": 0.05, "title_font_size": 12, "label_font_size": 10})
        lift = (eye - corners) * 1e-3
        fp = _quads(pv, corners + lift)
        fp.cell_data[self._bar_title()] = vals
        pl.add_mesh(fp, scalars=self._bar_title(), cmap="viridis", clim=clim, show_scalar_bar=False, pickable=False)
        _title(pl, "scene: camera, frustum, pixel rays and footprints", "scene_title", self._titles)
        # from the side (the camera's right), a little behind and above: the eye, the rays and
        # the surface they meet all in view
        focus = 0.5 * (eye + centres.mean(axis=0))
        view_eye = focus + (2.0 * np.asarray(cam.right) + 0.55 * np.asarray(cam.true_up) - 0.4 * np.asarray(cam.forward)) * reach
        pl.camera_position = [tuple(view_eye), tuple(focus), tuple(cam.true_up)]
        pl.reset_camera_clipping_range()
        self._scene_clim = clim

    def _bar_title(self):
        return colour_title(self.colour_by)

    def _draw_closeup(self, fp: Footprint):
        pv, pl, cam = self.pv, self.plotter, self.scene.camera
        pl.subplot(0, self._closeup_col)
        if not self._closeup_objects:
            self._draw_objects()
            self._closeup_objects = True
        k = self.neighbours
        c0, r0 = fp.col, fp.row
        around = [(c, r) for r in range(r0 - k, r0 + k + 1) for c in range(c0 - k, c0 + k + 1)
                  if 0 <= c < cam.width and 0 <= r < cam.height and self.frags.mask[r, c]]
        lattice, _ = pixel_footprints(self.scene, around, self.frags, self.maps)
        p = cam.to_camera(fp.corners)
        normal = cam.to_world(np.cross(p[1] - p[0], p[3] - p[0])[None])[0] - np.asarray(cam.position)
        normal /= np.linalg.norm(normal)
        eye = np.asarray(cam.position, float)
        centre = fp.corners.mean(axis=0)
        if normal @ (eye - centre) < 0:
            normal = -normal
        size = float(np.abs((lattice.reshape(-1, 3) - centre)).max()) if len(lattice) else 1.0
        lift = normal * size * 2e-3
        lat = _quads(pv, lattice + lift)
        pl.add_mesh(lat, style="wireframe", color=SKY, line_width=2, name="lattice", pickable=False)
        quad = _quads(pv, fp.corners[None] + 2 * lift)
        pl.add_mesh(quad, color=ORANGE, opacity=0.55, show_edges=True, edge_color=ORANGE, line_width=3, name="selected_quad",
                    pickable=False)
        value = fp.colour_value(self.colour_by)
        _title(pl, f"close-up: footprints of pixel ({c0}, {r0}) (orange) and its neighbours\n{self._bar_title()} {value:.2f}",
               "closeup_title", self._titles)
        # look along the surface normal, 'up' towards the footprint of the pixel above (farther away)
        up = fp.corners[0] + fp.corners[1] - fp.corners[2] - fp.corners[3]
        up -= normal * (up @ normal)
        pl.camera_position = [tuple(centre + normal * size * 10), tuple(centre), tuple(up / max(np.linalg.norm(up), 1e-300))]
        pl.enable_parallel_projection()
        pl.camera.parallel_scale = size * 1.15
        pl.reset_camera_clipping_range()

    # -- bottom row ------------------------------------------------------------------------
    def _draw_texture_panels(self, fp: Footprint):
        pv, pl = self.pv, self.plotter
        c, j = fp.centre, fp.jacobian
        ex, ey = j[:, 0], j[:, 1]
        para = c + UNIT_SQUARE @ np.stack([ex, ey])
        ang = np.linspace(0, 2 * np.pi, 97)[:-1]
        ellipse = c + 0.5 * (np.outer(np.cos(ang), ex) + np.outer(np.sin(ang), ey))
        shapes = [fp.shapes[name] for name in self.view_filters]
        pts = np.vstack([fp.quad, para] + [s.bounds_points() for s in shapes])
        extent = max(float(np.ptp(pts, axis=0).max()), 4.0) * 0.6
        lo, hi = c - extent, c + extent
        base = _grid_level(2 * extent)
        mip = fp.texture.mip(fp.options.linear_light)
        rip = fp.texture.rip(fp.options.linear_light)

        def grid_of(shape):  # the shape's level, at least coarse enough for the panel, within its pyramid
            a, b = max(shape.grid[0], base), max(shape.grid[1], base)
            if shape.pyramid == "rip":
                return min(a, rip.n_levels_u - 1), min(b, rip.n_levels_v - 1)
            return min(a, mip.n_levels - 1), min(b, mip.n_levels - 1)

        q = mip.n_levels - 1
        panels = [(f"{self.FOOTPRINT_PANEL}\nJ columns {np.hypot(*ex):.2f} and {np.hypot(*ey):.2f} texels", (min(base, q),) * 2,
                   [(fp.quad, ORANGE, 4), (para, BLUE, 2), (ellipse, GREEN, 2)], None)]
        for shape in shapes:
            panels.append((f"{shape.title}\n{shape.caption}", grid_of(shape),
                           [(fp.quad, ORANGE, 2)] + [(cpts, *CURVE_LOOK[style]) for cpts, style in shape.curves], shape))
        for k, (title, grid, curves, shape) in enumerate(panels):
            pl.subplot(1, k)
            g = _level_grid(pv, fp, grid, lo, hi)
            pl.add_mesh(g, scalars="texel", cmap="gray", clim=(0, 1), show_edges=True, edge_color="#9a9a9a", show_scalar_bar=False,
                        opacity=0.55, name="grid", pickable=False, lighting=False)
            for i in range(80):
                pl.renderer.remove_actor(f"curve{i}")
            for i, (cpts, colour, width) in enumerate(curves):
                pl.add_mesh(_polyline(pv, cpts, z=-0.02), color=colour, line_width=width, name=f"curve{i}", pickable=False)
            pl.renderer.remove_actor("points")
            if shape is not None and len(shape.points):
                look, size = POINT_LOOK[shape.point_style]
                cloud = pv.PolyData(np.column_stack([shape.points, np.full(len(shape.points), -0.03)]))
                if shape.point_style == "weighted":
                    cloud.point_data["weight"] = np.asarray(shape.weights, float)
                    pl.add_mesh(cloud, scalars="weight", cmap=look, point_size=size, render_points_as_spheres=True, show_scalar_bar=False,
                                name="points", pickable=False)
                else:
                    pl.add_mesh(cloud, color=look, point_size=size, render_points_as_spheres=True, name="points", pickable=False)
            _title(pl, title + f"\n(texel grid: level {grid[0] if grid[0] == grid[1] else grid})", "title", self._titles)
            pl.enable_parallel_projection()
            pl.camera.up = (0, -1, 0)  # seen from -z with v (rows) downwards, like the image; u to the right
            pl.camera.focal_point = (c[0], c[1], 0.0)
            pl.camera.position = (c[0], c[1], -extent * 10)
            pl.camera.parallel_scale = extent
            pl.reset_camera_clipping_range()

    # -- selection -------------------------------------------------------------------------
    def select(self, col: int, row: int) -> Footprint:
        """Select pixel (col, row): redraw its marker, close-up and texture panels."""
        fp = footprint(self.scene, int(col), int(row), self.frags, self.options, self.maps)
        self.selected, self.footprint = (int(col), int(row)), fp
        pl = self.plotter
        pl.suppress_rendering = True  # one render at the end, not one per actor replaced (8 s a click)
        try:
            self._redraw(fp, col, row)
        finally:
            pl.suppress_rendering = False
        if self.on_select is not None:
            self.on_select(fp)
        return fp

    def _redraw(self, fp, col, row):
        pl = self.plotter
        pl.subplot(0, 0)
        pl.add_mesh(_polyline(self.pv, [[col, -row], [col + 1, -row], [col + 1, -row - 1], [col, -row - 1]], z=0.5), color=ORANGE,
                    line_width=3, name="marker", pickable=False)
        s = 4.0
        pl.add_mesh(_polyline(self.pv, [[col - s, -row + s], [col + 1 + s, -row + s], [col + 1 + s, -row - 1 - s], [col - s, -row - 1 - s]],
                              z=0.5), color=YELLOW, line_width=2, name="marker_ring", pickable=False)
        self._draw_closeup(fp)
        self._draw_texture_panels(fp)
        pl.subplot(0, 0)

    def _step(self, direction: int):
        k = self.pixels.index(self.selected) if self.selected in self.pixels else -direction
        self.select(*self.pixels[(k + direction) % len(self.pixels)])
        self.plotter.render()

    def pixel_at(self, point):
        """The image pixel (col, row) under a world point of the image panel, or None."""
        col, row = int(math.floor(point[0])), int(math.floor(-point[1]))
        cam = self.scene.camera
        return (col, row) if 0 <= col < cam.width and 0 <= row < cam.height else None

    def _on_pick(self, point, picker=None):
        hit = self.pixel_at(point)
        if hit is None:
            return
        if not self.frags.mask[hit[1], hit[0]]:
            self.plotter.subplot(0, 0)
            _title(self.plotter, f"pixel {hit[0]},{hit[1]} shows the background: click the surface", "image_title", self._titles)
            return
        self.select(*hit)
        self.plotter.render()

    # -- output ----------------------------------------------------------------------------
    def screenshot(self, path) -> Path:
        """Render off screen to a PNG, written atomically."""
        path = Path(path)
        if path.suffix.lower() != ".png":
            raise ViewError(f"--screenshot must be a .png file, got {str(path)!r}")
        with atomic_path(path) as tmp:
            self.plotter.screenshot(tmp)
        return path

    def export_html(self, path) -> Path:
        """An interactive vtk.js page of all panels (trame-pyvista's ``export_html``), written
        atomically, with the panels' titles overlaid as HTML (vtk.js does not carry VTK's 2D text)."""
        path = Path(path)
        if path.suffix.lower() != ".html":
            raise ViewError(f"--html must be an .html file, got {str(path)!r}")
        from aliasing.components import require

        require("html")
        try:
            trame = self.plotter.trame
            with atomic_path(path) as tmp:
                trame.export_html(tmp)
                _add_titles(tmp, self._titles)
        except ImportError as e:  # a module trame-pyvista loads that `components` does not list yet
            raise MissingComponentError(f"--html could not load {e.name or 'a module'!r} ({type(e).__name__}: "
                                        f"{' '.join(str(e).split())}); run `pip install -e .` or install it") from None
        return path

    def show(self):
        self.plotter.show()

    def close(self):
        self.plotter.close()
