"""The exact map from pixel coordinates to texture coordinates of each triangle's plane.

A camera ray through pixel position (x, y) (x = column, y = row, continuous) meets the plane of a
triangle P0 + s e1 + t e2 where, by Cramer's rule on [e1 e2 -d] (s, t, lambda) = o - P0,

    s = (o - P0) . (e2 x (-d)) / D,   t = (o - P0) . ((-d) x e1) / D,   D = e1 . (e2 x (-d)),

with o, d the ray's origin and direction. For a perspective camera o = 0 and d is affine in
(x, y); for an orthographic one d is constant and o affine. Either way (s, t) -- and so (u, v),
which is affine in (s, t) on the triangle -- is a projective function of (x, y):

    (U, V, W) = M (x, y, 1),   u = U / W,   v = V / W.

This is the same map the rasterizer's perspective-correct interpolation evaluates at pixel centres
(attribute / z and 1 / z are affine in screen space), extended over the triangle's whole plane: the
ground-truth reference integrates it over pixel footprints, and 2 x 2 quad derivatives use it for
the helper pixels a GPU evaluates beyond a triangle's edges.
"""

from __future__ import annotations

import numpy as np

from aliasing.footprint import apply_map  # noqa: F401 (re-exported: the map is defined there)
from aliasing.camera import Camera

__all__ = ["projective_maps", "apply_map", "object_offsets", "depth_limits", "depth_keys"]


def _pixel_affine(camera: Camera):
    """Matrices A, B with ray origin o = A (x, y, 1) and direction d = B (x, y, 1) in camera space."""
    w, h = camera.width, camera.height
    if camera.is_perspective:
        f = camera.focal_px
        a = np.zeros((3, 3))
        b = np.array([[1 / f, 0, -w / (2 * f)], [0, -1 / f, h / (2 * f)], [0, 0, 1.0]])
    else:
        s = camera.ortho_scale
        a = np.array([[1 / s, 0, -w / (2 * s)], [0, -1 / s, h / (2 * s)], [0, 0, 0.0]])
        b = np.array([[0, 0, 0], [0, 0, 0], [0, 0, 1.0]])
    return a, b


def projective_maps(meshes, camera: Camera) -> np.ndarray:
    """M (T, 3, 3) per source triangle of all meshes, in object order (see `object_offsets`).

    Degenerate triangles get M = 0 (they never cover a pixel).
    """
    a, b = _pixel_affine(camera)
    out = []
    for mesh in meshes:
        pos, uv = mesh.corners()
        p = camera.to_camera(pos.reshape(-1, 3)).reshape(-1, 3, 3)
        p0, e1, e2 = p[:, 0], p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
        du1, du2 = uv[:, 1] - uv[:, 0], uv[:, 2] - uv[:, 0]
        m = np.zeros((len(p), 3, 3))
        if camera.is_perspective:
            # o = 0: numerators (-P0) . (e2 x (-d)) = d . (P0 x e2)... written as row vectors times B
            ns = np.cross(p0, e2)            # s numerator: d . (P0 x e2)
            nt = np.cross(e1, p0)            # t numerator: d . (e1 x P0)
            nd = -np.cross(e1, e2)           # D = -d . (e1 x e2)
            rs, rt, rd = ns @ b, nt @ b, nd @ b
        else:
            z = np.array([0.0, 0.0, 1.0])
            cs = np.cross(e2, -z)            # s = (o - P0) . cs / D
            ct = np.cross(-z, e1)            # t = (o - P0) . ct / D
            den = np.einsum("ij,ij->i", e1, cs)
            e3 = np.array([0.0, 0.0, 1.0])
            rs = cs @ a - np.einsum("ij,ij->i", p0, cs)[:, None] * e3
            rt = ct @ a - np.einsum("ij,ij->i", p0, ct)[:, None] * e3
            rd = den[:, None] * e3
        for k in range(2):
            m[:, k] = uv[:, 0, k, None] * rd + du1[:, k, None] * rs + du2[:, k, None] * rt
        m[:, 2] = rd
        ok = np.isfinite(m).all(axis=(1, 2)) & (np.abs(rd).sum(axis=1) > 0)
        m[~ok] = 0.0
        out.append(m)
    return np.concatenate(out) if out else np.zeros((0, 3, 3))


def depth_limits(meshes, camera: Camera) -> np.ndarray:
    """Per source triangle (sign, w_far, w_near) such that a pixel position (x, y) sees the plane
    between the near and far planes iff w_far <= sign W(x, y) <= w_near, W the map's denominator.

    Perspective: the hit depth is z = -(P0 . n) / W, so z > 0 needs sign W = -sign(P0 . n) and
    n <= z <= f becomes |P0 . n| / f <= |W| <= |P0 . n| / n. Orthographic: W is constant, every
    ray hits (sign W, 0, inf)."""
    out = []
    for mesh in meshes:
        pos, _ = mesh.corners()
        p = camera.to_camera(pos.reshape(-1, 3)).reshape(-1, 3, 3)
        n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        lim = np.zeros((len(p), 3))
        if camera.is_perspective:
            pn = np.einsum("ij,ij->i", p[:, 0], n)
            lim[:, 0] = -np.sign(pn)
            lim[:, 1] = np.abs(pn) / camera.far
            lim[:, 2] = np.abs(pn) / camera.near
        else:
            lim[:, 0] = np.sign(n[:, 2]) * -1.0
            lim[:, 1] = 0.0
            lim[:, 2] = np.inf
        out.append(lim)
    return np.concatenate(out) if out else np.zeros((0, 3))


def depth_keys(meshes, camera: Camera) -> np.ndarray:
    """Per source triangle (k_x, k_y, k_1, k_min, k_max): an affine depth key
    k(x, y) = k_x x + k_y y + k_1 of pixel position (x, y) on the triangle's plane, smaller is
    nearer, and the range [k_min, k_max] that lies between the near and far planes.

    Perspective: 1 / z is affine in screen space (the ray d = B (x, y, 1) meets the plane n.p =
    n.P0 at z = (n.P0) / (n.d)), so k = -1 / z, visible for -1/near <= k <= -1/far. Orthographic:
    z itself is affine, k = z in [near, far]. Two planes' keys differ by an affine function, so
    which is in front is a half-plane of the screen: the reference clips pixel squares by it.
    Degenerate (edge-on) triangles get k = 0 and an empty range."""
    a, b = _pixel_affine(camera)
    out = []
    for mesh in meshes:
        pos, _ = mesh.corners()
        p = camera.to_camera(pos.reshape(-1, 3)).reshape(-1, 3, 3)
        n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        pn = np.einsum("ij,ij->i", p[:, 0], n)
        key = np.zeros((len(p), 5))
        with np.errstate(divide="ignore", invalid="ignore"):
            if camera.is_perspective:
                key[:, :3] = -(n @ b) / pn[:, None]
                key[:, 3], key[:, 4] = -1.0 / camera.near, -1.0 / camera.far
            else:
                key[:, :3] = (pn[:, None] * np.array([0.0, 0.0, 1.0]) - n @ a) / n[:, 2:3]
                key[:, 3], key[:, 4] = camera.near, camera.far
        bad = ~np.isfinite(key[:, :3]).all(axis=1)
        key[bad] = [0.0, 0.0, 0.0, 1.0, -1.0]
        out.append(key)
    return np.concatenate(out) if out else np.zeros((0, 5))


def object_offsets(meshes) -> np.ndarray:
    """Index of each object's first triangle in `projective_maps`' output."""
    counts = [m.n_triangles for m in meshes]
    return np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64) if counts else np.zeros(0, np.int64)


