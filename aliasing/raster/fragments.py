"""`Fragments`: the per-pixel G-buffer the rasterizer hands to the filters."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Fragments"]


@dataclass(frozen=True, eq=False)
class Fragments:
    """Per-pixel results of rasterization, all (H, W, ...) arrays in float64 where real-valued.

    Attributes
    ----------
    mask : bool (H, W)          pixel centre covered by some triangle
    depth : (H, W)              z' = n + f - f n / z of the nearest fragment, inf where empty
    z : (H, W)                  camera-space depth z of that fragment, inf where empty
    triangle_id : int32 (H, W)  index of the source triangle within its object, -1 where empty
    object_id : int32 (H, W)    index of the object in the scene, -1 where empty
    uv : (H, W, 2)              texture coordinates (u, v) at the pixel centre, 0 where empty
    duv : (H, W, 2, 2)          exact d(u, v)/d(x, y) in uv units per pixel, x = column, y = row:
                                [[du/dx, du/dy], [dv/dx, dv/dy]]; 0 where empty
    bary : (H, W, 3)            perspective-correct barycentrics alpha of the fragment
    """

    mask: np.ndarray
    depth: np.ndarray
    z: np.ndarray
    triangle_id: np.ndarray
    object_id: np.ndarray
    uv: np.ndarray
    duv: np.ndarray
    bary: np.ndarray

    @property
    def shape(self) -> tuple:
        return self.mask.shape

    def texel_jacobian(self, width: int, height: int, where=None) -> np.ndarray:
        """Jacobian J in texels per pixel for a W x H texture, (N, 2, 2) for the pixels ``where``
        (default: the covered ones): row 0 scaled by W, row 1 by H."""
        sel = self.mask if where is None else where
        j = self.duv[sel].copy()
        j[:, 0, :] *= width
        j[:, 1, :] *= height
        return j
