"""Triangle meshes with per-vertex positions and texture coordinates (u, v)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aliasing.errors import GeometryError

__all__ = ["Mesh"]


def _array(name: str, value, shape_tail: tuple, dtype) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=dtype)
    except (TypeError, ValueError, OverflowError):
        raise GeometryError(f"{name} must be an array of numbers of shape (N, {shape_tail[0]}), got {type(value).__name__}") from None
    if a.ndim != 2 or a.shape[1:] != shape_tail:
        raise GeometryError(f"{name} must have shape (N, {shape_tail[0]}), got {a.shape}")
    return a


@dataclass(frozen=True, eq=False)
class Mesh:
    """An indexed triangle mesh in world space.

    Parameters
    ----------
    positions : (N, 3) float64
        Vertex positions in world units.
    uv : (N, 2) float64
        Texture coordinates; u runs along texture columns, v along rows (docs/texture-mapping.md). Values
        outside [0, 1] are wrapped by the texture's wrap mode.
    triangles : (M, 3) int64
        Vertex indices, either winding (nothing is back-face culled).

    Triangles whose vertices are repeated or collinear are kept; the rasterizer gives them no pixels.
    Non-finite positions or uv are refused here, so that no NaN can reach a frame. The three
    arrays are read-only copies of what was given.
    """

    positions: np.ndarray
    uv: np.ndarray
    triangles: np.ndarray

    def __post_init__(self):
        p = _array("mesh.positions", self.positions, (3,), np.float64)
        uv = _array("mesh.uv", self.uv, (2,), np.float64)
        t = np.asarray(self.triangles)
        if t.size == 0:
            t = t.reshape(0, 3)
        if t.ndim != 2 or t.shape[1] != 3:
            raise GeometryError(f"mesh.triangles must have shape (M, 3), got {t.shape}")
        if t.size and not np.issubdtype(t.dtype, np.integer):
            if not np.all(np.equal(np.mod(t, 1), 0)):
                raise GeometryError("mesh.triangles must hold whole vertex indices")
        t = t.astype(np.int64)
        if len(uv) != len(p):
            raise GeometryError(f"mesh.uv has {len(uv)} rows but mesh.positions has {len(p)}; give one (u, v) per vertex")
        if not np.all(np.isfinite(p)):
            bad = int(np.argwhere(~np.isfinite(p))[0, 0])
            raise GeometryError(f"mesh.positions[{bad}] is not finite ({p[bad].tolist()}); every vertex needs finite coordinates")
        if not np.all(np.isfinite(uv)):
            bad = int(np.argwhere(~np.isfinite(uv))[0, 0])
            raise GeometryError(f"mesh.uv[{bad}] is not finite ({uv[bad].tolist()}); every vertex needs finite (u, v)")
        if t.size and (t.min() < 0 or t.max() >= len(p)):
            raise GeometryError(f"mesh.triangles index vertices 0..{len(p) - 1}, got indices in [{t.min()}, {t.max()}]")
        # read-only copies: a caller's later write cannot change the mesh, nor the mesh's arrays be
        # written (a write raises) once other meshes, plans or caches share them
        for name, a in (("positions", p), ("uv", uv), ("triangles", t)):
            a = np.array(a, copy=True)
            a.flags.writeable = False
            object.__setattr__(self, name, a)

    @property
    def n_triangles(self) -> int:
        return len(self.triangles)

    def corners(self):
        """Per-triangle vertex positions (M, 3, 3) and uvs (M, 3, 2)."""
        return self.positions[self.triangles], self.uv[self.triangles]

    def transformed(self, matrix, offset=(0.0, 0.0, 0.0)) -> "Mesh":
        """The mesh with positions mapped to ``positions @ matrix.T + offset``."""
        m = np.asarray(matrix, dtype=np.float64)
        return Mesh(self.positions @ m.T + np.asarray(offset, dtype=np.float64), self.uv, self.triangles)
