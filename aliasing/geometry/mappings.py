"""Procedural texture coordinates (cylinder, sphere, cube, plane) and proxy-object mappings.

For some surfaces the (u, v) texture coordinates are generated procedurally; for complex ones they
are assigned on a proxy (cylinder, cube, sphere) and carried to the target along the proxy's
surface normal, along the target's surface normal, or along rays from a centre point or a centre
line (Bier and Sloan 1986; docs/texture-mapping.md).

Seams: where (u, v) wraps (the cylinder's and sphere's u = 0 = 1 meridian, the sphere's poles, the
cube's cut edges) the vertices are duplicated, one copy per side, so that no triangle straddles the
seam: each triangle's interpolation, and so the Jacobian the rasterizer derives from it, sees the
coordinates of its own side and never a jump of 1 (the bug that makes renderers pick the coarsest
MIP level along seams).

Conventions: the proxies are centred at the origin with their axis along y (the cylinder's and the
sphere's poles); v grows downwards in the image of a texture, so v = 0 is the top (y = h for the
cylinder, the north pole for the sphere).

References
----------
.. [1] E. Bier and K. Sloan, "Two-Part Texture Mappings", IEEE CG&A 6(9), 1986.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from aliasing.errors import GeometryError
from aliasing.limits import MAX_SEGMENTS
from aliasing.geometry.mesh import Mesh

__all__ = ["cylinder", "sphere", "cube", "cylinder_uv", "sphere_uv", "cube_uv", "CUBE_FACES", "cube_edges",
           "proxy_uv", "PROXIES", "PROXY_METHODS", "vertex_normals", "load_mesh"]

TWO_PI = 2.0 * math.pi


def _count(name, n, lo=1):
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < lo or n > MAX_SEGMENTS:
        raise GeometryError(f"{name} must be a whole number in [{lo}, {MAX_SEGMENTS}], got {n!r}")
    return int(n)


def _grid_triangles(n_cols: int, n_rows: int) -> np.ndarray:
    """Triangles of a (n_rows + 1) x (n_cols + 1) vertex grid, row-major."""
    i, j = np.meshgrid(np.arange(n_cols), np.arange(n_rows), indexing="xy")
    a = (j * (n_cols + 1) + i).ravel()
    b, c, d = a + 1, a + n_cols + 1, a + n_cols + 2
    return np.concatenate([np.stack([a, d, b], 1), np.stack([a, c, d], 1)])


# -- procedural mappings ----------------------------------------------------------------------------
def cylinder_uv(points, height: float = 1.0) -> np.ndarray:
    """u = phi / 2 pi with phi = atan2(z, x) in [0, 2 pi), v = 1 - y / h (u in [0, 1] to
    phi in [0, 2 pi], v in [0, 1] to y in [0, h]; v = 0 at the top)."""
    p = np.asarray(points, float)
    phi = np.mod(np.arctan2(p[:, 2], p[:, 0]), TWO_PI)
    return np.stack([phi / TWO_PI, 1.0 - p[:, 1] / height], 1)


def cylinder(n_around: int = 64, n_height: int = 8, radius: float = 1.0, height: float = 2.0) -> Mesh:
    """The side of a cylinder (no caps: a cap's uv would pinch to its centre), y in [0, h], with procedural uv and
    a duplicated seam column (u = 0 and u = 1 at phi = 0)."""
    n_around, n_height = _count("cylinder n_around", n_around, 3), _count("cylinder n_height", n_height)
    k = np.arange(n_around + 1)
    phi = k * TWO_PI / n_around
    y = np.linspace(height, 0.0, n_height + 1)  # row 0 at the top (v = 0)
    pp, yy = np.meshgrid(phi, y, indexing="xy")
    pos = np.stack([radius * np.cos(pp).ravel(), yy.ravel(), radius * np.sin(pp).ravel()], 1)
    uv = np.stack([(pp / TWO_PI).ravel(), (1.0 - yy / height).ravel()], 1)
    return Mesh(pos, uv, _grid_triangles(n_around, n_height))


def sphere_uv(points) -> np.ndarray:
    """Latitude-longitude: u = phi / 2 pi (phi = atan2(z, x) in [0, 2 pi)), v = theta / pi with
    theta the angle from the north pole (+y)."""
    p = np.asarray(points, float)
    r = np.linalg.norm(p, axis=1)
    phi = np.mod(np.arctan2(p[:, 2], p[:, 0]), TWO_PI)
    theta = np.arccos(np.clip(p[:, 1] / np.where(r > 0, r, 1.0), -1.0, 1.0))
    return np.stack([phi / TWO_PI, theta / math.pi], 1)


def sphere(n_lon: int = 64, n_lat: int = 32, radius: float = 1.0) -> Mesh:
    """A latitude-longitude sphere with a duplicated seam meridian and one pole vertex per column
    (so a pole triangle carries its own u, not the average of all)."""
    n_lon, n_lat = _count("sphere n_lon", n_lon, 3), _count("sphere n_lat", n_lat, 2)
    u = np.arange(n_lon + 1) / n_lon
    v = np.arange(n_lat + 1) / n_lat
    uu, vv = np.meshgrid(u, v, indexing="xy")
    phi, theta = uu * TWO_PI, vv * math.pi
    pos = radius * np.stack([(np.sin(theta) * np.cos(phi)).ravel(), np.cos(theta).ravel(), (np.sin(theta) * np.sin(phi)).ravel()], 1)
    uv = np.stack([uu.ravel(), vv.ravel()], 1)
    return Mesh(pos, uv, _grid_triangles(n_lon, n_lat))


#: The unwrapped cross: face -> (column, row) of its cell in a 4 x 3 layout, and its frame
#: (centre direction, u direction, v direction) on the unit cube.
CUBE_FACES = {
    "+y": ((1, 0), (0, 1, 0), (1, 0, 0), (0, 0, 1)),
    "-x": ((0, 1), (-1, 0, 0), (0, 0, 1), (0, -1, 0)),
    "+z": ((1, 1), (0, 0, 1), (1, 0, 0), (0, -1, 0)),
    "+x": ((2, 1), (1, 0, 0), (0, 0, -1), (0, -1, 0)),
    "-z": ((3, 1), (0, 0, -1), (-1, 0, 0), (0, -1, 0)),
    "-y": ((1, 2), (0, -1, 0), (1, 0, 0), (0, 0, -1)),
}


def _face_of(p):
    a = np.abs(p)
    axis = np.argmax(a, axis=1)
    sign = np.sign(p[np.arange(len(p)), axis])
    names = np.array([["-x", "+x"], ["-y", "+y"], ["-z", "+z"]])
    return names[axis, (sign > 0).astype(int)]


def cube_uv(points, faces=None) -> np.ndarray:
    """The cross layout: the face a point projects to (largest |coordinate|, or ``faces``), then
    (s, t) in [-1, 1]^2 on it, mapped into that face's cell of the 4 x 3 layout."""
    p = np.asarray(points, float)
    faces = _face_of(p) if faces is None else np.asarray(faces)
    uv = np.empty((len(p), 2))
    for name, ((col, row), n, du, dv) in CUBE_FACES.items():
        sel = faces == name
        if not sel.any():
            continue
        q = p[sel] / np.abs(p[sel] @ np.asarray(n, float))[:, None]  # onto the face plane
        s, t = q @ np.asarray(du, float), q @ np.asarray(dv, float)
        uv[sel, 0] = (col + (s + 1) / 2) / 4
        uv[sel, 1] = (row + (t + 1) / 2) / 3
    return uv


def cube(n: int = 8, size: float = 2.0) -> Mesh:
    """A cube of side ``size`` centred at the origin, each face an n x n grid with its own vertices
    (so every face carries its own cell of the cross layout)."""
    n = _count("cube n", n)
    pos, uv, tris = [], [], []
    k = np.linspace(-1.0, 1.0, n + 1)
    ss, tt = np.meshgrid(k, k, indexing="xy")
    for _name, ((col, row), nrm, du, dv) in CUBE_FACES.items():
        p = np.asarray(nrm, float) + ss.ravel()[:, None] * np.asarray(du, float) + tt.ravel()[:, None] * np.asarray(dv, float)
        base = sum(len(x) for x in pos)
        pos.append(p * size / 2)
        uv.append(np.stack([(col + (ss.ravel() + 1) / 2) / 4, (row + (tt.ravel() + 1) / 2) / 3], 1))
        tris.append(_grid_triangles(n, n) + base)
    return Mesh(np.concatenate(pos), np.concatenate(uv), np.concatenate(tris))


def cube_edges() -> dict:
    """The cube's 12 edges, each (face a, face b) -> True where the cross layout keeps the
    texture continuous across it (the faces are neighbours in the layout along that edge), False
    where it is cut (the texture jumps)."""
    out = {}
    names = list(CUBE_FACES)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            na, nb = np.asarray(CUBE_FACES[a][1]), np.asarray(CUBE_FACES[b][1])
            if na @ nb != 0:
                continue  # opposite faces share no edge
            # a point on the shared edge, mapped through both faces
            p = ((na + nb) * (1.0 - 1e-12))[None, :] + 0.3 * np.cross(na, nb)[None, :]
            ua, ub = cube_uv(p, [a]), cube_uv(p, [b])
            out[(a, b)] = bool(np.allclose(ua, ub, atol=1e-9))
    return out


# -- proxies ---------------------------------------------------------------------------------------
PROXIES = ("cylinder", "sphere", "cube")
PROXY_METHODS = ("proxy_normal", "target_normal", "centre")


def vertex_normals(mesh: Mesh) -> np.ndarray:
    """Area-weighted vertex normals (unit length; zero where a vertex has no area around it)."""
    p = mesh.positions[mesh.triangles]
    fn = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    n = np.zeros_like(mesh.positions)
    for k in range(3):
        np.add.at(n, mesh.triangles[:, k], fn)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.where(length > 0, n / np.where(length > 0, length, 1.0), 0.0)


def _proxy_point_uv(proxy, q, height):
    if proxy == "cylinder":
        return cylinder_uv(q, height)
    if proxy == "sphere":
        return sphere_uv(q)
    return cube_uv(q)


def _ray_hit(proxy, o, d, radius, height, forward: bool):
    """Where rays o + t d meet the proxy surface: the first hit with t >= 0 (``forward``, rays from
    a centre), or the nearest hit either way (lines along a normal)."""
    d = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
    if proxy == "sphere":
        b = np.einsum("ij,ij->i", o, d)
        c = np.einsum("ij,ij->i", o, o) - radius**2
        disc = np.sqrt(np.maximum(b * b - c, 0.0))
        t1, t2 = -b - disc, -b + disc
    elif proxy == "cylinder":
        a = d[:, 0] ** 2 + d[:, 2] ** 2
        b = o[:, 0] * d[:, 0] + o[:, 2] * d[:, 2]
        c = o[:, 0] ** 2 + o[:, 2] ** 2 - radius**2
        disc = np.sqrt(np.maximum(b * b - a * c, 0.0))
        a = np.where(a > 0, a, np.inf)
        t1, t2 = (-b - disc) / a, (-b + disc) / a
    else:  # axis-aligned cube of half-side `radius`: slab method
        with np.errstate(divide="ignore", invalid="ignore"):
            lo = (-radius - o) / d
            hi = (radius - o) / d
        tmin = np.nanmax(np.minimum(lo, hi), axis=1)
        tmax = np.nanmin(np.maximum(lo, hi), axis=1)
        t1, t2 = tmin, tmax
    if forward:
        t = np.where(t1 >= 0, t1, t2)
    else:
        t = np.where(np.abs(t1) <= np.abs(t2), t1, t2)
    return o + t[:, None] * d


def proxy_uv(target: Mesh, proxy: str, method: str, *, radius: float = 1.0, height: float = 2.0,
             translate=(0.0, 0.0, 0.0)) -> Mesh:
    """``target`` with texture coordinates carried from a ``proxy`` (centred at the origin, axis
    along y; radius (half-side for the cube) and height as the procedural meshes, the whole proxy
    moved by ``translate`` in the target's coordinates) by ``method``:

    - ``proxy_normal``: along the proxy's surface normal: the proxy point whose normal line passes
      through the vertex (radial from the axis for the cylinder, from the centre for the sphere,
      along the nearest face's normal for the cube);
    - ``target_normal``: along the target's vertex normal: the ray from the vertex along its normal
      (the nearer hit either way) meets the proxy there; where it does not (a cylinder's normal
      line that leaves the side above or below it, or runs parallel to the axis) the vertex takes
      its ``proxy_normal`` coordinates;
    - ``centre``: along the ray from the centre point (sphere, cube) or the centre line (cylinder:
      the axis point at the vertex's height) through the vertex.

    The seams are then cut (`_cut_seams`): vertices where triangles on the two sides of a seam
    need different (u, v) are duplicated, so the result may have more vertices than ``target``
    (same triangles, same order, same positions at each corner).
    """
    if proxy not in PROXIES:
        raise GeometryError(f"proxy must be one of {', '.join(PROXIES)}, got {proxy!r}")
    if method not in PROXY_METHODS:
        raise GeometryError(f"proxy method must be one of {', '.join(PROXY_METHODS)}, got {method!r}")
    shift = np.asarray(translate, float)
    if shift.shape != (3,) or not np.all(np.isfinite(shift)):
        raise GeometryError(f"proxy translate must be 3 finite numbers [x, y, z], got {translate!r}")
    p = target.positions - shift  # in the proxy's own frame
    if method == "proxy_normal":
        # the uv functions of the cylinder and sphere depend only on the angle (and height): the
        # radial normal line through the vertex meets the proxy where the vertex's own uv is
        q = p.copy()
        if proxy == "cube":  # orthogonally onto the nearest face, inside its square
            axis = np.argmax(np.abs(p), axis=1)
            q = np.clip(p, -radius, radius)
            q[np.arange(len(p)), axis] = np.sign(p[np.arange(len(p)), axis]) * radius
    elif method == "target_normal":
        q = _ray_hit(proxy, p, vertex_normals(target), radius, height, forward=False)
        bad = ~np.isfinite(q).all(axis=1)
        if proxy == "cylinder":  # the side has no caps: a normal line leaving it above or below misses it
            bad |= (q[:, 1] < 0.0) | (q[:, 1] > height)
        q[bad] = p[bad]
    else:
        if proxy == "cylinder":
            centre = np.stack([np.zeros(len(p)), p[:, 1], np.zeros(len(p))], 1)
        else:
            centre = np.zeros_like(p)
        q = _ray_hit(proxy, centre, p - centre, radius, height, forward=True)
        bad = ~np.isfinite(q).all(axis=1)
        q[bad] = p[bad]
    return _cut_seams(target.positions, _proxy_point_uv(proxy, q, height), target.triangles, proxy, q, radius, p, method)


def _cut_seams(positions, uv, tris, proxy, q, radius, p, method) -> Mesh:
    """Give every triangle texture coordinates from one side of each seam, duplicating the vertices
    where the sides differ, as the procedural meshes are built (a target mesh knows nothing of the
    proxy's seams, and one triangle interpolating u from 0.97 to 0.02 squeezes the whole texture
    into it and sends its Jacobian, and so the MIP level, to the coarsest).

    - cylinder, sphere: corners on the proxy's axis (phi undefined: the poles, the cylinder's centre
      line) take the mean u of the triangle's other corners; a triangle whose u spans more than 1/2
      crosses the u = 0 = 1 meridian, and its corners with u < 1/2 get u + 1 (the texture's repeat
      makes u and u + 1 the same texel);
    - cube: a triangle belongs to the face its corners' mean proxy point projects to, and corners
      that project to another face are carried onto that face instead, by the same method
      (``proxy_normal``: orthogonally, clipped to the face's square; ``centre``: along the ray from the
      centre to the face's plane; ``target_normal``: the proxy point from the centre onto the face's
      plane), so no triangle spans two cells of the cross layout.

    ``positions`` are the target's, ``p`` the same points in the proxy's frame.
    """
    cuv = uv[tris].copy()  # (T, 3, 2): one (u, v) per triangle corner
    cq = q[tris]
    if proxy in ("cylinder", "sphere"):
        on_axis = np.hypot(cq[..., 0], cq[..., 2]) <= 1e-9 * max(radius, 1.0)
        u = cuv[..., 0]
        span = np.where(on_axis, -np.inf, u).max(axis=1) - np.where(on_axis, np.inf, u).min(axis=1)
        u = np.where((span > 0.5)[:, None] & (u < 0.5) & ~on_axis, u + 1.0, u)  # all on the axis: span -inf
        off = (~on_axis).sum(axis=1)
        mean = np.where(on_axis, 0.0, u).sum(axis=1) / np.maximum(off, 1)
        cuv[..., 0] = np.where(on_axis & (off > 0)[:, None], mean[:, None], u)
    else:
        face = _face_of(cq.mean(axis=1))
        own = _face_of(cq.reshape(-1, 3)).reshape(-1, 3)
        normal = np.array([CUBE_FACES[f][1] for f in face], float)
        cp = p[tris]
        if method == "proxy_normal":  # orthogonally onto the triangle's face, inside its square
            onto = np.clip(cp, -radius, radius)
            onto = onto - np.einsum("tkj,tj->tk", onto, normal)[..., None] * normal[:, None, :] + radius * normal[:, None, :]
        else:  # centrally: the ray from the centre through the target point (centre) or the proxy point
            onto = cp if method == "centre" else cq
        other = (own != face[:, None]) & (np.einsum("tkj,tj->tk", onto, normal) > 1e-9 * radius)
        if other.any():
            t, k = np.nonzero(other)
            cuv[t, k] = cube_uv(onto[t, k], face[t])
    # the target's vertices stay as they are, first; each distinct (vertex, u, v) a corner now
    # needs instead is appended once (corners that agree share it)
    p = positions
    tris = tris.copy()
    moved = np.any(cuv != uv[tris], axis=2)
    if not moved.any():
        return Mesh(p, uv, tris)
    key = np.concatenate([tris[moved].astype(float)[:, None], cuv[moved]], axis=1)
    uniq, inverse = np.unique(key, axis=0, return_inverse=True)
    tris[moved] = len(p) + inverse.reshape(-1)
    src = uniq[:, 0].astype(np.int64)
    return Mesh(np.concatenate([p, p[src]]), np.concatenate([uv, uniq[:, 1:]]), tris)


def load_mesh(path, *, need_uv: bool | None = None) -> Mesh:
    """Read a triangle mesh: OBJ through the project's reader (`aliasing.geometry.obj`: v/vt
    indices, seams, polygons, OBJ's bottom-up v turned to ours), PLY, STL, ... through meshio
    (triangles and quads, no uv: zeros). ``need_uv`` True: a mesh without texture coordinates
    on every corner is refused (nothing else will assign them); False: a proxy will, zeros are
    fine; None: as False, but an OBJ with vt on some faces only is refused.
    A folder, a missing or empty file and a file without faces are refused, naming the path."""
    p = Path(path)
    if p.is_dir():
        raise GeometryError(f"mesh file {str(p)!r} is a folder, not a mesh file (an empty path = \"\" names the scene's own folder); "
                            f"give the path of an OBJ, PLY or STL file")
    if not p.is_file():
        raise GeometryError(f"cannot read mesh file {str(p)!r}: it does not exist; check the path "
                            f"(a relative path is relative to the scene file's folder)")
    if p.stat().st_size == 0:
        raise GeometryError(f"mesh file {str(p)!r} is empty; give an OBJ, PLY or STL file with faces")
    if p.suffix.lower() == ".obj":
        from aliasing.geometry.obj import read_obj

        return read_obj(p, need_uv=need_uv)
    import meshio

    try:
        m = meshio.read(str(p))
    except Exception as e:  # meshio raises many types for unreadable files
        raise GeometryError(f"cannot read mesh file {str(p)!r}: {' '.join(str(e).split()) or type(e).__name__}") from None
    tris = [c.data for c in m.cells if c.type == "triangle"]
    quads = [c.data for c in m.cells if c.type == "quad"]
    for q in quads:
        tris.append(np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]]))
    if not tris or not sum(len(t) for t in tris):
        raise GeometryError(f"mesh file {str(p)!r} has no triangles or quads: nothing to draw; give a mesh with faces")
    if need_uv:
        raise GeometryError(f"mesh file {str(p)!r}: texture coordinates are read from OBJ files only (vt), and this object has "
                            f"no proxy to assign them; add proxy = \"cylinder\", \"sphere\" or \"cube\", or give an OBJ with vt")
    pos = np.asarray(m.points, float)[:, :3]
    return Mesh(pos, np.zeros((len(pos), 2)), np.concatenate(tris))
