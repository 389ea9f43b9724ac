"""Scene files (TOML): camera, textures, objects and render settings, validated at the edge.

Every key, with its type, default and meaning, is in ``docs/file-reference.md``, generated from
the table the parser takes its keys from (`aliasing.file_reference`, with an example file);
``studies/oblique_plane.toml`` is the example scene.

Every error names the field (``camera.fov_y``, ``objects[1].distance``) and says how to fix it;
unknown keys get a did-you-mean.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from aliasing.camera import PROJECTIONS, Camera, check_frame_memory
from aliasing import limits
from aliasing.errors import AliasingError, SceneError, suggest
from aliasing.file_reference import key_names, key_variants
from aliasing.filters import DEFAULT_FILTER, FilterOptions
from aliasing.geometry import Mesh, checker_plane, grid, mappings
from aliasing.raster import INTERPOLATIONS
from aliasing.methods import check_method, is_peer, parse_options, unknown_message
from aliasing.texture import BUNDLED_IMAGES, Texture, bundled_image, checkerboard, read_texture
from aliasing.texture.colour_space import ENCODINGS
from aliasing.texture.wrap import WRAP_MODES

__all__ = ["Scene", "SceneObject", "RenderSettings", "load_scene", "parse_scene", "parse_texture", "OBJECT_TYPES"]

OBJECT_TYPES = ("checker_plane", "grid", "plane", "mesh", "cylinder", "sphere", "cube", "file")


@dataclass(frozen=True)
class RenderSettings:
    """How a scene is shaded: filter name and options, uv interpolation, background colour."""

    filter: str = DEFAULT_FILTER
    interpolation: str = "perspective"
    background: tuple = (0.18, 0.18, 0.18)
    options: FilterOptions = field(default_factory=FilterOptions)


@dataclass(frozen=True, eq=False)
class SceneObject:
    """One mesh and the name of the texture it carries."""

    mesh: Mesh
    texture: str
    description: dict = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class Scene:
    """A validated scene: camera, named textures, objects and render settings."""

    camera: Camera
    textures: dict
    objects: list
    render: RenderSettings = field(default_factory=RenderSettings)
    source: str = "<scene>"

    def with_render(self, **changes) -> "Scene":
        """A copy with some render settings replaced (``filter=``, ``interpolation=`` ...)."""
        return replace(self, render=replace(self.render, **changes))


# -- small checkers that name the field ---------------------------------------------------------
class _Ctx:
    def __init__(self, source: str):
        self.source = source

    def fail(self, where: str, msg: str):
        raise SceneError(f"{self.source}: {where} {msg}" if where else f"{self.source}: {msg}")

    def keys(self, table, where: str, allowed):
        if not isinstance(table, dict):
            self.fail(where, f"must be a table, got {type(table).__name__}")
        for key in table:
            if key not in allowed:
                self.fail(f"{where}.{key}" if where else key, f"is not a known key{suggest(key, allowed)}; valid keys: {', '.join(allowed)}")

    def number(self, table, key, where, default=None, *, lo=None, hi=None, lo_open=False, hi_open=False, integer=False):
        if key not in table:
            if default is None:
                self.fail(f"{where}.{key}", "is required")
            return default
        v = table[key]
        name = f"{where}.{key}"
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            self.fail(name, f"must be a {'whole number' if integer else 'number'}, got {v!r}")
        if integer and (not float(v).is_integer()):
            self.fail(name, f"must be a whole number, got {v!r}")
        if not math.isfinite(v):
            self.fail(name, f"must be finite, got {v!r}")
        if lo is not None and (v < lo or (lo_open and v == lo)):
            self.fail(name, f"must be {'>' if lo_open else '>='} {lo}, got {v}")
        if hi is not None and (v > hi or (hi_open and v == hi)):
            self.fail(name, f"must be {'<' if hi_open else '<='} {hi}, got {v}")
        return int(v) if integer else float(v)

    def vector(self, table, key, where, n, default=None, bound=limits.MAX_COORD):
        if key not in table:
            if default is None:
                self.fail(f"{where}.{key}", f"is required ({n} numbers)")
            return tuple(default)
        v = table[key]
        if not isinstance(v, list) or len(v) != n or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in v):
            self.fail(f"{where}.{key}", f"must be a list of {n} numbers, got {v!r}")
        if not all(math.isfinite(x) for x in v):
            self.fail(f"{where}.{key}", f"must hold finite numbers, got {v!r}")
        if any(abs(x) > bound for x in v):
            self.fail(f"{where}.{key}", f"must hold numbers within +-{bound:g}, got {v!r}")
        return tuple(float(x) for x in v)

    def choice(self, table, key, where, choices, default):
        v = table.get(key, default)
        if not isinstance(v, str) or v not in choices:
            self.fail(f"{where}.{key}", f"must be one of {', '.join(choices)}, got {v!r}{suggest(v, choices)}")
        return v

    def matrix(self, table, key, where, cols, dtype=float, bound=limits.MAX_COORD):
        if key not in table:
            self.fail(f"{where}.{key}", f"is required (a list of [{', '.join(['x'] * cols)}] rows)")
        v = table[key]
        ok = isinstance(v, list) and all(
            isinstance(r, list) and len(r) == cols and all(not isinstance(x, bool) and isinstance(x, (int, float)) for x in r) for r in v
        )
        if not ok:
            self.fail(f"{where}.{key}", f"must be a list of rows of {cols} numbers, got {str(v)[:80]}")
        a = np.asarray(v, dtype=np.float64).reshape(-1, cols)
        if not np.all(np.isfinite(a)):
            self.fail(f"{where}.{key}", "must hold finite numbers (no nan or inf)")
        if a.size and np.max(np.abs(a)) > bound:
            self.fail(f"{where}.{key}", f"must hold numbers within +-{bound:g}, got {np.max(np.abs(a)):g}")
        if dtype is int:
            if not np.all(a == np.round(a)):
                self.fail(f"{where}.{key}", "must hold whole vertex indices")
            return a.astype(np.int64)
        return a


# -- sections ----------------------------------------------------------------------------------
# every section's keys, in the order messages list them: the table that documents them (docs/file-reference.md)
_CAMERA_KEYS = key_names("scene", "camera")


def _camera(ctx: _Ctx, t: dict) -> Camera:
    ctx.keys(t, "camera", _CAMERA_KEYS)
    res = t.get("resolution", [512, 512])
    if isinstance(res, int) and not isinstance(res, bool):
        res = [res, res]
    if not (isinstance(res, list) and len(res) == 2 and all(isinstance(x, int) and not isinstance(x, bool) for x in res)):
        ctx.fail("camera.resolution", f"must be [width, height] in whole pixels, got {res!r}")
    if not all(1 <= x <= limits.MAX_RESOLUTION for x in res):
        ctx.fail("camera.resolution", f"must be between 1 and {limits.MAX_RESOLUTION} pixels per side, got {res}")
    projection = ctx.choice(t, "projection", "camera", PROJECTIONS, "perspective")
    try:
        check_frame_memory(res[0], res[1])
    except AliasingError as e:
        ctx.fail("", str(e))
    try:
        return Camera(
            position=ctx.vector(t, "position", "camera", 3, (0.0, 0.0, 0.0)),
            target=ctx.vector(t, "target", "camera", 3, (0.0, 0.0, 1.0)),
            up=ctx.vector(t, "up", "camera", 3, (0.0, 1.0, 0.0)),
            fov_y=ctx.number(t, "fov_y", "camera", 60.0, lo=0, hi=180, lo_open=True, hi_open=True),
            width=res[0],
            height=res[1],
            near=ctx.number(t, "near", "camera", 0.01, lo=0, lo_open=True, hi=limits.MAX_COORD),
            far=ctx.number(t, "far", "camera", 1000.0, lo=0, lo_open=True, hi=limits.MAX_COORD * 1e3),
            projection=projection,
            ortho_height=ctx.number(t, "ortho_height", "camera", 2.0, lo=limits.MIN_LENGTH, hi=limits.MAX_COORD),
        )
    except SceneError:
        raise
    except AliasingError as e:  # the file's field names, not the Camera's
        ctx.fail("", str(e).replace("camera.width", "camera.resolution[0]").replace("camera.height", "camera.resolution[1]"))


_TEX_KEYS = key_variants("scene", "textures.NAME")  # kind -> keys


def _int_or_pair(ctx, t, key, where, default):
    v = t.get(key, default)
    ok = (isinstance(v, int) and not isinstance(v, bool)) or (
        isinstance(v, list) and len(v) == 2 and all(isinstance(x, int) and not isinstance(x, bool) for x in v)
    )
    if not ok or min(np.atleast_1d(v)) < 1:
        ctx.fail(f"{where}.{key}", f"must be a positive whole number or [along u, along v], got {v!r}")
    return v


def _texture(ctx: _Ctx, name: str, t: dict, base: Path) -> Texture:
    where = f"textures.{name}"
    if not isinstance(t, dict):
        ctx.fail(where, f"must be a table, got {type(t).__name__}")
    kind = ctx.choice(t, "kind", where, tuple(_TEX_KEYS), "checker")
    ctx.keys(t, where, _TEX_KEYS[kind])
    wrap = ctx.choice(t, "wrap", where, tuple(WRAP_MODES), "repeat")
    try:
        if kind == "checker":
            size = _int_or_pair(ctx, t, "size", where, 256)
            if max(np.atleast_1d(size)) > limits.MAX_CHECKER_SIDE:
                ctx.fail(f"{where}.size", f"must be at most {limits.MAX_CHECKER_SIDE} texels per side, got {size}")
            checks = _int_or_pair(ctx, t, "checks", where, 8)
            if max(np.atleast_1d(checks)) > limits.MAX_CHECKS:
                ctx.fail(f"{where}.checks", f"must be at most {limits.MAX_CHECKS} per axis, got {checks}")
            colors = ctx.matrix(t, "colors", where, 3, bound=limits.MAX_COLOUR) if "colors" in t else ((0.0, 0.0, 0.0), (1.0, 1.0, 1.0))
            if len(colors) != 2:
                ctx.fail(f"{where}.colors", f"must be two colours [[r, g, b], [r, g, b]], got {len(colors)}")
            encoding = ctx.choice(t, "encoding", where, ENCODINGS, "linear")
            tex = checkerboard(size, checks, colors, encoding=encoding, wrap=wrap)
        elif kind == "skimage":
            if "image" not in t:
                ctx.fail(f"{where}.image", f"is required: one of scikit-image's bundled images {', '.join(BUNDLED_IMAGES)}")
            image = ctx.choice(t, "image", where, BUNDLED_IMAGES, None)
            tex = bundled_image(image, encoding=ctx.choice(t, "encoding", where, ENCODINGS, "srgb"), wrap=wrap)
        else:
            if not isinstance(t.get("path"), str):
                ctx.fail(f"{where}.path", "is required: the image file to read (PNG, EXR, TIFF)")
            path = Path(t["path"])
            if not path.is_absolute():
                path = base / path
            enc = t.get("encoding")
            if enc is not None:
                enc = ctx.choice(t, "encoding", where, ENCODINGS, None)
            tex = read_texture(path, encoding=enc, wrap=wrap)
        if "border" in t:
            border = ctx.vector(t, "border", where, tex.channels, bound=limits.MAX_COLOUR)
            tex = Texture(tex.data, tex.encoding, tex.wrap, border, tex.analytic)
        return tex
    except SceneError:
        raise
    except AliasingError as e:
        ctx.fail(where, f"is invalid: {e}")


_OBJ_KEYS = key_variants("scene", "objects[]")  # type -> keys


def _rotation_matrix(deg) -> np.ndarray:
    """R = Rz Ry Rx for rotations in degrees about the world x, y, z axes (x applied first)."""
    ax, ay, az = (math.radians(d) for d in deg)
    rx = np.array([[1, 0, 0], [0, math.cos(ax), -math.sin(ax)], [0, math.sin(ax), math.cos(ax)]])
    ry = np.array([[math.cos(ay), 0, math.sin(ay)], [0, 1, 0], [-math.sin(ay), 0, math.cos(ay)]])
    rz = np.array([[math.cos(az), -math.sin(az), 0], [math.sin(az), math.cos(az), 0], [0, 0, 1]])
    return rz @ ry @ rx


def _triangles(ctx: _Ctx, where: str, total: list, n: int, count: int, field: str = "subdivisions") -> int:
    """Refuse, before building it, a mesh of ``count`` triangles that takes the scene past
    `limits.MAX_TRIANGLES` or the memory available; ``total`` accumulates the scene's triangles.
    Returns ``n`` (the parameter that sets the count, named ``field``)."""
    total[0] += count
    if total[0] > limits.MAX_TRIANGLES:
        ctx.fail(f"{where}.{field.split(' ')[0]}", f"makes {count:,} triangles (the scene {total[0]:,}), more than the "
                 f"{limits.MAX_TRIANGLES:,} a scene may hold; lower {field}")
    msg = limits.check_memory(total[0] * limits.BYTES_PER_TRIANGLE, f"{count:,} triangles", f"lower {field}", 0.5)
    if msg:
        ctx.fail(f"{where}.{field.split(' ')[0]}", msg)
    return n


def _quads(ctx: _Ctx, where: str, total: list, n: int, per_quad: int) -> int:
    """`_triangles` for n x n quads of ``per_quad`` triangles (2 for a plane, 12 for a cube's six faces)."""
    return _triangles(ctx, where, total, n, per_quad * n * n)


def _object(ctx: _Ctx, k: int, t: dict, camera: Camera, textures: dict, base: Path = Path("."), ntri: list | None = None) -> SceneObject:
    where = f"objects[{k}]"
    ntri = [0] if ntri is None else ntri
    if not isinstance(t, dict):
        ctx.fail(where, f"must be a table, got {type(t).__name__}")
    if "type" not in t:
        ctx.fail(f"{where}.type", f"is required: one of {', '.join(OBJECT_TYPES)}")
    kind = ctx.choice(t, "type", where, OBJECT_TYPES, None)
    ctx.keys(t, where, _OBJ_KEYS[kind])
    tex = t.get("texture")
    if tex is not None and not isinstance(tex, str):
        ctx.fail(f"{where}.texture", f"must be the name of one texture (a string), got {tex!r}; defined: {', '.join(textures)}")
    if tex is None:
        if len(textures) != 1:
            ctx.fail(f"{where}.texture", f"is required when the scene has several textures: one of {', '.join(textures)}")
        tex = next(iter(textures))
    if tex not in textures:
        ctx.fail(f"{where}.texture", f"names no texture: {tex!r}{suggest(tex, textures)}; defined: {', '.join(textures)}")
    try:
        if kind == "checker_plane":
            mesh = checker_plane(
                camera,
                size=ctx.number(t, "size", where, 1.0, lo=limits.MIN_LENGTH, hi=limits.MAX_COORD),
                repeats=ctx.number(t, "repeats", where, 1.0, lo=0, lo_open=True, hi=limits.MAX_REPEATS),
                distance=ctx.number(t, "distance", where, 2.0, lo=limits.MIN_LENGTH, hi=limits.MAX_COORD),
                obliquity=ctx.number(t, "obliquity", where, 0.0, lo=0, hi=90),
                rotation=ctx.number(t, "rotation", where, 0.0, lo=-limits.MAX_COORD, hi=limits.MAX_COORD),
                subdivisions=_quads(ctx, where, ntri, ctx.number(t, "subdivisions", where, 1, lo=1, hi=limits.MAX_SUBDIVISIONS, integer=True), 2),
            )
        else:
            if kind in ("grid", "plane"):
                mesh = grid(
                    _quads(ctx, where, ntri, ctx.number(t, "subdivisions", where, 1, lo=1, hi=limits.MAX_SUBDIVISIONS, integer=True)
                           if kind == "grid" else 1, 2),
                    ctx.number(t, "width", where, 1.0, lo=limits.MIN_LENGTH, hi=limits.MAX_COORD),
                    ctx.number(t, "height", where, 1.0, lo=limits.MIN_LENGTH, hi=limits.MAX_COORD),
                    ctx.vector(t, "uv0", where, 2, (0.0, 0.0), bound=limits.MAX_UV),
                    ctx.vector(t, "uv1", where, 2, (1.0, 1.0), bound=limits.MAX_UV),
                )
            elif kind == "cylinder":
                na = ctx.number(t, "n_around", where, 64, lo=3, hi=limits.MAX_SEGMENTS, integer=True)
                nh = ctx.number(t, "n_height", where, 8, lo=1, hi=limits.MAX_SEGMENTS, integer=True)
                _triangles(ctx, where, ntri, na, 2 * na * nh, "n_around x n_height")
                mesh = mappings.cylinder(na, nh, ctx.number(t, "radius", where, 1.0, lo=limits.MIN_LENGTH, hi=limits.MAX_COORD),
                                         ctx.number(t, "height", where, 2.0, lo=limits.MIN_LENGTH, hi=limits.MAX_COORD))
            elif kind == "sphere":
                nlon = ctx.number(t, "n_lon", where, 64, lo=3, hi=limits.MAX_SEGMENTS, integer=True)
                nlat = ctx.number(t, "n_lat", where, 32, lo=2, hi=limits.MAX_SEGMENTS, integer=True)
                _triangles(ctx, where, ntri, nlon, 2 * nlon * nlat, "n_lon x n_lat")
                mesh = mappings.sphere(nlon, nlat, ctx.number(t, "radius", where, 1.0, lo=limits.MIN_LENGTH, hi=limits.MAX_COORD))
            elif kind == "cube":
                sub = ctx.number(t, "subdivisions", where, 8, lo=1, hi=limits.MAX_SEGMENTS, integer=True)
                mesh = mappings.cube(_quads(ctx, where, ntri, sub, 12), ctx.number(t, "size", where, 2.0, lo=limits.MIN_LENGTH, hi=limits.MAX_COORD))
            else:
                if kind == "file":
                    if not isinstance(t.get("path"), str):
                        ctx.fail(f"{where}.path", "is required: an OBJ, PLY or STL mesh file")
                    path = Path(t["path"]) if Path(t["path"]).is_absolute() else base / t["path"]
                    mesh = mappings.load_mesh(path, need_uv="proxy" not in t)  # its own uv, unless a proxy gives them
                else:
                    pos = ctx.matrix(t, "positions", where, 3)
                    uv = ctx.matrix(t, "uvs", where, 2, bound=limits.MAX_UV) if "uvs" in t or "proxy" not in t else np.zeros((len(pos), 2))
                    tris = ctx.matrix(t, "triangles", where, 3, dtype=int)
                    mesh = Mesh(pos, uv, tris)
                for key in ("proxy_radius", "proxy_height", "proxy_translate", "method"):
                    if key in t and "proxy" not in t:
                        ctx.fail(f"{where}.{key}", f"needs a proxy: add proxy = one of {', '.join(mappings.PROXIES)}, or remove {key}")
                if "proxy" in t:
                    proxy = ctx.choice(t, "proxy", where, mappings.PROXIES, None)
                    method = ctx.choice(t, "method", where, mappings.PROXY_METHODS, "centre")
                    mesh = mappings.proxy_uv(mesh, proxy, method, radius=ctx.number(t, "proxy_radius", where, 1.0, lo=limits.MIN_LENGTH, hi=limits.MAX_COORD),
                                             height=ctx.number(t, "proxy_height", where, 2.0, lo=limits.MIN_LENGTH, hi=limits.MAX_COORD),
                                             translate=ctx.vector(t, "proxy_translate", where, 3, (0.0, 0.0, 0.0)))
            if kind in ("mesh", "file"):
                _triangles(ctx, where, ntri, 0, len(mesh.triangles), "triangles")
            rot = _rotation_matrix(ctx.vector(t, "rotate", where, 3, (0.0, 0.0, 0.0)))
            mesh = mesh.transformed(rot, ctx.vector(t, "translate", where, 3, (0.0, 0.0, 0.0)))
        if not np.all(np.isfinite(mesh.uv)) or (len(mesh.uv) and np.max(np.abs(mesh.uv)) > limits.MAX_UV):
            ctx.fail(where, f"has texture coordinates beyond +-{limits.MAX_UV:g} (repeats, uv0/uv1 or uvs too large); lower them")
    except SceneError:
        raise
    except AliasingError as e:
        ctx.fail(where, f"is invalid: {e}")
    return SceneObject(mesh, tex, dict(t))


_RENDER_KEYS = key_names("scene", "render")


def _render(ctx: _Ctx, t: dict) -> RenderSettings:
    ctx.keys(t, "render", _RENDER_KEYS)
    opts = t.get("options", {})
    if not isinstance(opts, dict):
        ctx.fail("render.options", f"must be a table of filter options, got {type(opts).__name__}")
    method = t.get("filter", DEFAULT_FILTER)
    try:
        method = check_method(method)  # a filter, "reference" or a peer (gl:trilinear ...)
    except AliasingError as e:
        ctx.fail("render.filter", f"is invalid: {e}" if is_peer(method) else unknown_message(method))
    try:  # the filter's own options (its descriptor's) with the shared ones, for this filter
        options = parse_options(method, opts, "render.options")
    except AliasingError as e:
        ctx.fail("", str(e) if "render.options" in str(e) else f"render.options: {e}")
    return RenderSettings(
        filter=method,
        interpolation=ctx.choice(t, "interpolation", "render", INTERPOLATIONS, "perspective"),
        background=ctx.vector(t, "background", "render", 3, (0.18, 0.18, 0.18), bound=limits.MAX_COLOUR),
        options=options,
    )


def parse_texture(table: dict, *, name: str = "texture", source: str = "<texture>", base: Path | str = ".") -> Texture:
    """One ``[textures.NAME]`` table (kind "checker", "skimage" or "file") as a `Texture`,
    validated as in a scene file (a study's ``[textures.NAME]`` tables go through here too)."""
    return _texture(_Ctx(source), name, table, Path(base))


def parse_scene(data: dict, *, source: str = "<scene>", base: Path | str = ".") -> Scene:
    """Validate a scene given as a parsed TOML mapping; relative texture paths resolve from ``base``."""
    ctx = _Ctx(source)
    ctx.keys(data, "", key_names("scene", ""))
    if "plugins" in data:  # before the render table: a plug-in registers the filter it may name
        from aliasing.plugins import load_plugins

        try:
            load_plugins(data["plugins"], base=base, where=f"{source}: plugins")
        except AliasingError as e:
            raise SceneError(str(e)) from None
    camera = _camera(ctx, data.get("camera", {}))
    if "texture" in data and "textures" in data:
        ctx.fail("texture", "and [textures.*] cannot both be given; name each texture under [textures.NAME]")
    tables = {"default": data["texture"]} if "texture" in data else data.get("textures", {"default": {}})
    if not isinstance(tables, dict) or not tables:
        ctx.fail("textures", "must hold at least one [textures.NAME] table")
    textures = {name: _texture(ctx, name, t, Path(base)) for name, t in tables.items()}
    objs = data.get("objects")
    if not isinstance(objs, list) or not objs:
        ctx.fail("objects", "is required: at least one [[objects]] table (e.g. type = \"checker_plane\")")
    ntri = [0]
    objects = [_object(ctx, k, t, camera, textures, Path(base), ntri) for k, t in enumerate(objs)]
    render = _render(ctx, data.get("render", {}))
    return Scene(camera, textures, objects, render, source)


def read_toml_text(p: Path, what: str, give: str, error) -> str:
    """The text of a TOML file, or ``error`` saying why not: missing, a folder, unreadable, not UTF-8."""
    if p.is_dir():
        raise error(f"{what} file {str(p)!r} is a folder, not a file; give the path of {give}")
    if not p.is_file():
        raise error(f"{what} file {str(p)!r} does not exist; give the path of {give}")
    try:
        return p.read_text(encoding="utf-8")
    except UnicodeDecodeError as e:
        raise error(f"{p}: is not UTF-8 text (byte {e.start} cannot be decoded); save it as UTF-8") from None
    except OSError as e:
        raise error(f"cannot read {what} file {str(p)!r} ({e.strerror}); check its permissions") from None


def load_scene(path) -> Scene:
    """Read and validate a scene TOML file."""
    p = Path(path)
    text = read_toml_text(p, "scene", "a .toml scene", SceneError)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SceneError(f"{p}: malformed TOML: {e}; check the quoting and brackets there") from None
    return parse_scene(data, source=str(p), base=p.parent)
