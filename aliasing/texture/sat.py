"""Summed-area tables (Crow 1984): exact box integrals of a texture over any rectangle.

S[j, i] = sum of (T - T[0, 0]) over texels [0:j, 0:i] in float64 (the "wider type": float32 sums of a 4096^2
texture would lose 7 bits), shape (H + 1, W + 1, C). The integral of the piecewise-constant
(box-reconstructed) texture over [0, x] x [0, y] in texel units is the bilinear interpolation of S
at (x, y), so any rectangle's integral is four such values.
"""

from __future__ import annotations

import numpy as np

__all__ = ["SummedAreaTable"]


class SummedAreaTable:
    """The SAT of a texture's linear-light texels; ``mirror`` textures get the table of their
    2W x 2H period (mirrored copies) so that the periodic formula applies to them too."""

    def __init__(self, texture):
        base = texture.linear.astype(np.float64)
        if texture.wrap == "mirror":
            base = np.concatenate([base, base[:, ::-1]], axis=1)
            base = np.concatenate([base, base[::-1]], axis=0)
        h, w, c = base.shape
        # sums of T - T[0, 0]: smaller magnitudes, and exactly zero for a constant texture
        self.offset = base[0, 0].copy()
        table = np.zeros((h + 1, w + 1, c))
        np.cumsum(np.cumsum(base - self.offset, axis=0), axis=1, out=table[1:, 1:])
        self.table = table
        self.period = (w, h)
        self.base_bytes = texture.nbytes

    @property
    def nbytes(self) -> int:
        return int(self.table.nbytes)

    def storage_ratio(self) -> float:
        """Table bytes over the base level's bytes (float64 against float32: about 2, x4 more for mirror)."""
        return self.nbytes / self.base_bytes
