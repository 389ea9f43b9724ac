"""Clipping triangles against half-spaces in camera space (near plane, guard band).

Sutherland-Hodgman, one plane at a time. A triangle with one vertex behind the near plane becomes a
quadrilateral (two triangles), one with two behind becomes a smaller triangle; nothing is ever
projected through z = 0. Attributes (u, v) are affine on the 3D triangle, so interpolating them
linearly along a cut 3D edge is exact.

Where two triangles share an edge, both compute the cut point on it from the same two endpoints in
the same (canonical, lexicographic) order, so the new vertex is bitwise identical in both and the
rasterizer's shared-edge rule still covers every pixel exactly once.
"""

from __future__ import annotations

import numpy as np

__all__ = ["clip_triangles"]


def _cut(p: tuple, q: tuple, dp: float, dq: float) -> tuple:
    """Point where the segment p-q crosses the plane, computed from a canonical endpoint order."""
    if q < p:
        p, q, dp, dq = q, p, dq, dp
    t = dp / (dp - dq)
    return tuple(pi + t * (qi - pi) for pi, qi in zip(p, q))


def _clip_polygon(poly: list, plane: tuple) -> list:
    # each vertex's signed distance once (it was computed as an edge's start and again as the
    # previous edge's end: the same expression, the same value); a polygon inside comes back as it is
    a, b, c, offset = plane
    d = [a * p[0] + b * p[1] + c * p[2] + offset for p in poly]
    if all(x >= 0 for x in d):  # (a NaN distance is not >= 0, as in the loop below)
        return poly
    out = []
    n = len(poly)
    for k in range(n):
        p, q = poly[k], poly[(k + 1) % n]
        dp, dq = d[k], d[(k + 1) % n]
        if dp >= 0:
            out.append(p)
        if (dp >= 0) != (dq >= 0):
            out.append(_cut(p, q, dp, dq))
    return out


def clip_triangles(cam_pos: np.ndarray, uv: np.ndarray, planes: np.ndarray, stats: dict | None = None):
    """Clip triangles against half-spaces ``planes @ [x, y, z, 1] >= 0``.

    Parameters
    ----------
    cam_pos : (M, 3, 3) camera-space vertex positions per triangle
    uv : (M, 3, 2) texture coordinates per vertex
    planes : (P, 4) half-space coefficients

    Returns
    -------
    cam_pos, uv : the surviving and cut triangles, (K, 3, 3) and (K, 3, 2)
    source : (K,) index of the input triangle each output triangle came from
    stats : dict, optional; ``cut`` and ``dropped`` are incremented by the triangles cut or dropped
    """
    m = len(cam_pos)
    if m == 0:
        return cam_pos.reshape(0, 3, 3), uv.reshape(0, 3, 2), np.zeros(0, np.int64)
    d = np.einsum("mvk,pk->mvp", cam_pos, planes[:, :3]) + planes[:, 3]  # (M, 3, P)
    inside = d >= 0
    keep = inside.all(axis=(1, 2))
    gone = (~inside).all(axis=1).any(axis=1)  # all three vertices outside one plane
    cut = ~keep & ~gone
    if stats is not None:
        stats["cut"] = stats.get("cut", 0) + int(cut.sum())
        stats["dropped"] = stats.get("dropped", 0) + int(gone.sum())
    pos_out = [cam_pos[keep]]
    uv_out = [uv[keep]]
    src_out = [np.nonzero(keep)[0]]
    extra_pos, extra_uv, extra_src = [], [], []
    # polygons as tuples of Python floats (x, y, z, u, v): a few vertices each, where numpy's
    # per-call overhead on 5-element arrays made the clipper 0.6 ms of the example frame's setup
    plane_rows = [tuple(map(float, pl)) for pl in planes]
    for i in np.nonzero(cut)[0]:
        poly = [tuple(map(float, cam_pos[i, k])) + tuple(map(float, uv[i, k])) for k in range(3)]
        for plane in plane_rows:
            poly = _clip_polygon(poly, plane)
            if len(poly) < 3:
                break
        for k in range(1, len(poly) - 1):
            tri = (poly[0], poly[k], poly[k + 1])
            extra_pos.append([v[:3] for v in tri])
            extra_uv.append([v[3:] for v in tri])
            extra_src.append(i)
    if extra_pos:
        pos_out.append(np.asarray(extra_pos, dtype=np.float64))
        uv_out.append(np.asarray(extra_uv, dtype=np.float64))
        src_out.append(np.asarray(extra_src, dtype=np.int64))
    return np.concatenate(pos_out), np.concatenate(uv_out), np.concatenate(src_out).astype(np.int64)
