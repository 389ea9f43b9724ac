"""MIP and RIP pyramids: box-filtered reductions built lazily, with storage accounting.

MIP (Williams 1983): level k is the texture reduced by 2^k along both axes,
down to 1 x 1; L = floor(log2 max(W, H)) + 1 levels, level sizes w_k = max(1, floor(W / 2^k)) and
likewise h_k (OpenGL 4.6 section 8.14.3). RIP (docs/texture-mapping.md, "MIP and RIP maps"): level (i, j) is reduced by
2^i along u and 2^j along v, each axis on its own.

Reduction: each coarse texel is the exact area average of the finer level over the coarse texel's
footprint. For an even size this is the 2 x 2 box average; for an odd size n -> floor(n / 2) each
output texel spans n / floor(n / 2) input texels (e.g. 2.5), and input texels cut by a boundary
contribute in proportion to their overlap, so every level keeps the mean of the base exactly (up
to rounding). An axis of size 1 stays 1.

Colour: by default the reduction averages linear light (sRGB texels are decoded through
colour-science first), so a black/white checker's coarse level is 0.5 linear (188 in 8-bit sRGB).
``linear_light=False`` averages the encoded values and decodes each level afterwards: the common
mistake the ablation study shows (a coarse level of 128 encoded, 0.216 linear).
"""

from __future__ import annotations


import numpy as np
from numba import njit, prange

from aliasing.texture.colour_space import decode

__all__ = ["MipPyramid", "RipPyramid", "mip_level_count", "reduce_axis", "MIP_STORAGE_LIMIT", "RIP_STORAGE_LIMIT"]

#: Closed forms (docs/texture-mapping.md): 1 + 1/4 + 1/16 + ... = 4/3 and (4/3) (1 + 2 (1/2 + 1/4 + ...)) = 4.
MIP_STORAGE_LIMIT = 4.0 / 3.0
RIP_STORAGE_LIMIT = 4.0


def mip_level_count(width: int, height: int) -> int:
    """L = floor(log2 max(W, H)) + 1 (exact in integers)."""
    return int(max(width, height)).bit_length()


def _level_size(n: int, k: int) -> int:
    return max(1, n >> k)


def reduce_axis(a: np.ndarray, axis: int) -> np.ndarray:
    """Halve one axis (n -> max(1, floor(n / 2))) by exact area averaging, in float64 sums."""
    n = a.shape[axis]
    m = max(1, n // 2)
    if m == n:
        return a
    if n % 2 == 0:
        a0 = np.take(a, np.arange(0, n, 2), axis=axis)
        a1 = np.take(a, np.arange(1, n, 2), axis=axis)
        return ((a0.astype(np.float64) + a1) * 0.5).astype(a.dtype)
    # odd: weights[i, j] = |[j, j+1) n [i s, (i+1) s)| / s with s = n / m
    s = n / m
    edges = np.arange(m + 1) * s
    j = np.arange(n)
    lo = np.maximum(edges[:-1, None], j[None, :])
    hi = np.minimum(edges[1:, None], j[None, :] + 1)
    w = np.clip(hi - lo, 0.0, None) / s
    out = np.tensordot(w, np.moveaxis(a.astype(np.float64), axis, 0), axes=(1, 0))
    return np.moveaxis(out, 0, axis).astype(a.dtype)


@njit(cache=True, parallel=True)
def _box2x2(a, out):
    """out[r, c] = mean of the 2 x 2 block a[2r:2r+2, 2c:2c+2], summed in float64."""
    for r in prange(out.shape[0]):
        for c in range(out.shape[1]):
            for ch in range(out.shape[2]):
                out[r, c, ch] = 0.25 * (np.float64(a[2 * r, 2 * c, ch]) + a[2 * r, 2 * c + 1, ch]
                                        + a[2 * r + 1, 2 * c, ch] + a[2 * r + 1, 2 * c + 1, ch])


def _halve_both(a: np.ndarray) -> np.ndarray:
    h, w = a.shape[:2]
    if h % 2 == 0 and w % 2 == 0:
        out = np.empty((h // 2, w // 2, a.shape[2]), dtype=a.dtype)
        _box2x2(a, out)
        return out
    return reduce_axis(reduce_axis(a, 1), 0)


def _read_only(a: np.ndarray) -> np.ndarray:
    """A read-only view of a kept level: a caller writing into it would change every later frame."""
    v = a.view()
    v.flags.writeable = False
    return v


def _pack(levels):
    """Levels (h, w, C) as one flat float32 buffer, offsets, widths and heights for the kernels."""
    sizes = np.array([lv.size for lv in levels], dtype=np.int64)
    off = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
    buf = np.concatenate([lv.ravel() for lv in levels])
    widths = np.array([lv.shape[1] for lv in levels], dtype=np.int64)
    heights = np.array([lv.shape[0] for lv in levels], dtype=np.int64)
    return buf, off, widths, heights


class _Pyramid:
    def __init__(self, texture, linear_light: bool = True):
        self.texture = texture
        self.linear_light = bool(linear_light)
        self.encoding = texture.encoding
        base = texture.linear if self.linear_light else np.asarray(texture.data, dtype=np.float32)
        self._stored = {self._base_key(): np.ascontiguousarray(base, dtype=np.float32)}
        self._decoded = {}

    def _to_linear(self, key, arr):
        if self.linear_light or self.encoding == "linear":
            return arr
        if key not in self._decoded:
            self._decoded[key] = np.ascontiguousarray(decode(arr, self.encoding), dtype=np.float32)
        return self._decoded[key]

    @property
    def base_bytes(self) -> int:
        return int(self._stored[self._base_key()].nbytes)

    def built_keys(self) -> list:
        """Levels built so far (lazily: only those asked for and the chain below them)."""
        return sorted(self._stored)

    def nbytes(self, built_only: bool = False) -> int:
        """Bytes of the levels' arrays: the built ones, or every level (building them)."""
        if not built_only:
            for key in self.all_keys():
                self._get(key)
        return int(sum(a.nbytes for a in self._stored.values()))

    def storage_ratio(self) -> float:
        """Bytes of all levels over the base level's bytes, measured from the arrays."""
        return self.nbytes() / self.base_bytes


class MipPyramid(_Pyramid):
    """A MIP map of a `Texture`, levels built on first use. ``level(k)`` is linear light (H_k, W_k, C)."""

    def _base_key(self):
        return 0

    @property
    def n_levels(self) -> int:
        return mip_level_count(self.texture.width, self.texture.height)

    def all_keys(self):
        return list(range(self.n_levels))

    def size(self, k: int) -> tuple:
        """(w_k, h_k) = (max(1, floor(W / 2^k)), max(1, floor(H / 2^k)))."""
        return _level_size(self.texture.width, k), _level_size(self.texture.height, k)

    def _get(self, k: int) -> np.ndarray:
        if k not in self._stored:
            self._stored[k] = np.ascontiguousarray(_halve_both(self._get(k - 1)))
        return self._stored[k]

    def set_levels(self, levels) -> "MipPyramid":
        """Replace levels 1.. with given arrays (a prefiltered chain, or test patterns such as
        piglit's one colour per level); each must have level k's size and the base's channels."""
        for k, lv in enumerate(levels, start=1):
            a = np.ascontiguousarray(lv, dtype=np.float32)
            want = (self.size(k)[1], self.size(k)[0], self.texture.channels)
            if a.shape != want:
                raise ValueError(f"MIP level {k} must have shape {want}, got {a.shape}")
            self._stored[k] = a
        self._decoded.clear()  # decoded levels and packed buffers are stale
        return self

    def level(self, k: int) -> np.ndarray:
        if not 0 <= k < self.n_levels:
            raise IndexError(f"MIP level {k} outside 0..{self.n_levels - 1}")
        return _read_only(self._to_linear(k, self._get(k)))

    def finite_storage_ratio(self) -> float:
        """sum_k w_k h_k / (W H): the closed form for this texture's finite number of levels."""
        w, h = self.texture.width, self.texture.height
        return sum(self.size(k)[0] * self.size(k)[1] for k in range(self.n_levels)) / (w * h)

    def packed(self, max_level: int):
        """Levels 0..max_level packed for compiled kernels: (flat float32 buffer, offsets, widths,
        heights); level k is ``buf[off[k]: off[k] + h w C].reshape(h, w, C)``. One packing is
        kept, of the levels up to the coarsest asked for so far: a max_level within it gets views
        of its first levels (level k starts at the same offset whatever the last level is), one
        beyond it packs again and replaces it. A study's frames asking for different coarsest
        levels so hold one copy of the chain, not one per level, and no level is built before a
        frame asks for it."""
        max_level = int(min(max(max_level, 0), self.n_levels - 1))
        kept = self._decoded.get("packed")
        if kept is None or len(kept[1]) <= max_level:
            # kept: packing a 4096^2 chain copies 270 MB, measured at 75 ms per frame otherwise
            kept = self._decoded["packed"] = _pack([self.level(k) for k in range(max_level + 1)])
        buf, off, widths, heights = kept
        k = max_level + 1
        if len(off) == k:
            return kept
        end = int(off[max_level] + widths[max_level] * heights[max_level] * self.texture.channels)
        return buf[:end], off[:k], widths[:k], heights[:k]


class RipPyramid(_Pyramid):
    """A RIP map: level (i, j) reduced 2^i along u (width) and 2^j along v (height), lazily."""

    def _base_key(self):
        return (0, 0)

    @property
    def n_levels_u(self) -> int:
        return int(self.texture.width).bit_length()

    @property
    def n_levels_v(self) -> int:
        return int(self.texture.height).bit_length()

    def all_keys(self):
        return [(i, j) for i in range(self.n_levels_u) for j in range(self.n_levels_v)]

    def size(self, i: int, j: int) -> tuple:
        return _level_size(self.texture.width, i), _level_size(self.texture.height, j)

    def _get(self, key) -> np.ndarray:
        if key not in self._stored:
            i, j = key
            if i > 0:
                self._stored[key] = np.ascontiguousarray(reduce_axis(self._get((i - 1, j)), 1))
            else:
                self._stored[key] = np.ascontiguousarray(reduce_axis(self._get((i, j - 1)), 0))
        return self._stored[key]

    def level(self, i: int, j: int) -> np.ndarray:
        if not (0 <= i < self.n_levels_u and 0 <= j < self.n_levels_v):
            raise IndexError(f"RIP level ({i}, {j}) outside (0..{self.n_levels_u - 1}, 0..{self.n_levels_v - 1})")
        return _read_only(self._to_linear((i, j), self._get((i, j))))

    def packed(self, max_i: int, max_j: int):
        """Levels (i, j), i <= max_i, j <= max_j, packed for compiled kernels: (buffer, offsets,
        widths, heights) indexed by i * (max_j + 1) + j."""
        max_i = int(min(max(max_i, 0), self.n_levels_u - 1))
        max_j = int(min(max(max_j, 0), self.n_levels_v - 1))
        if ("packed", max_i, max_j) in self._decoded:
            return self._decoded[("packed", max_i, max_j)]
        self._decoded[("packed", max_i, max_j)] = _pack([self.level(i, j) for i in range(max_i + 1) for j in range(max_j + 1)])
        return self._decoded[("packed", max_i, max_j)]

    def finite_storage_ratio(self) -> float:
        """sum_i sum_j w_i h_j / (W H) for this texture's finite level counts."""
        w, h = self.texture.width, self.texture.height
        su = sum(_level_size(w, i) for i in range(self.n_levels_u))
        sv = sum(_level_size(h, j) for j in range(self.n_levels_v))
        return su * sv / (w * h)
