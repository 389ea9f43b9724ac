"""`Fragments`: the per-pixel G-buffer the rasterizer hands to the filters."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numba import njit, prange

from aliasing.footprint import texel_jacobian
from aliasing.raster.interpolate import uv_jacobian_at

__all__ = ["Fragments", "FrameBuffers", "JacobianTerms"]


@dataclass(frozen=True, eq=False)
class JacobianTerms:
    """The exact uv Jacobian of a frame in two halves: per pixel the rasterized triangle and the
    camera depth z, per triangle its constant derivatives (`aliasing.raster.kernel.jacobian_terms`).
    `aliasing.raster.interpolate.uv_jacobian_at` makes d(u, v)/d(x, y) of a pixel from them and
    its uv where a filter reads it; a (H, W, 2, 2) Jacobian buffer would be 32 more bytes a pixel
    for the rasterizer to write and every footprint filter to read.

    Attributes
    ----------
    triangle : int32 (P,)      flat per pixel: the row of the triangle tables (-1: no triangle)
    z : (P,)                   flat per pixel: the depth 1 / D of the perspective-correct uv
    coef : (T, 4), dd : (T, 2), perspective : bool (T,)   per triangle (`jacobian_terms`)
    """

    triangle: np.ndarray
    z: np.ndarray
    coef: np.ndarray
    dd: np.ndarray
    perspective: np.ndarray

    def args(self) -> tuple:
        """The five arrays as the tuple the compiled kernels take (`uv_jacobian_at`'s ``terms``)."""
        return (self.triangle, self.z, self.coef, self.dd, self.perspective)

    @classmethod
    def explicit(cls, jacobian: np.ndarray) -> "JacobianTerms":
        """Terms that give back the (N, 2, 2) ``jacobian`` itself at pixel k: one constant
        triangle per pixel (the public ``sample`` calls run the fused passes' kernels on these)."""
        n = len(jacobian)
        return cls(np.arange(n, dtype=np.int32), np.ones(n), np.ascontiguousarray(jacobian, dtype=np.float64).reshape(n, 4),
                   np.zeros((n, 2)), np.zeros(n, dtype=np.bool_))


@dataclass(frozen=True, eq=False)
class Fragments:
    """Per-pixel results of rasterization, all (H, W, ...) arrays in float64 where real-valued.

    Attributes
    ----------
    mask : bool (H, W)          pixel centre covered by some triangle
    depth : (H, W)              z' = n + f - f n / z of the nearest fragment, inf where empty (None
                                when rasterized with ``depth_test=False``: no z-buffer)
    z : (H, W)                  camera-space depth z of that fragment, inf where empty (None when
                                rasterized with ``jacobian=False`` and ``extras=False``)
    raster_triangle : int32 (H, W)  index of the fragment's triangle among the rasterized ones
                                (after clipping), -1 where empty
    uv : (H, W, 2)              texture coordinates (u, v) at the pixel centre, 0 where empty
    bary : (H, W, 3)            perspective-correct barycentrics alpha of the fragment within the
                                rasterized triangle (a near-plane cut makes sub-triangles)
    source_triangle, source_object : int32 (T,)   per rasterized triangle, its triangle within
                                its object and the object's index in the scene
    jacobian_terms : JacobianTerms   the exact uv Jacobian, made per pixel where it is read (None
                                when rasterized with ``jacobian=False``); it is made from ``uv``,
                                so change a copy of uv, never these fragments' own

    Made on first use from these (and kept; into the frame's `FrameBuffers` when it has them):

    triangle_id : int32 (H, W)  index of the source triangle within its object, -1 where empty
    object_id : int32 (H, W)    index of the object in the scene, -1 where empty
    duv : (H, W, 2, 2)          exact d(u, v)/d(x, y) in uv units per pixel, x = column, y = row:
                                [[du/dx, du/dy], [dv/dx, dv/dy]]; 0 where empty (None without
                                the Jacobian terms)
    """

    mask: np.ndarray
    depth: np.ndarray
    z: np.ndarray
    raster_triangle: np.ndarray
    uv: np.ndarray
    bary: np.ndarray
    source_triangle: np.ndarray
    source_object: np.ndarray
    jacobian_terms: JacobianTerms = None
    buffers: "FrameBuffers" = field(default=None, repr=False)
    generation: int = field(default=0, repr=False)

    def check_current(self):
        """Refuse to make anything from these fragments once a later frame has been rasterized
        into their `FrameBuffers`: their per-pixel arrays then hold that frame's triangles, which
        this frame's per-triangle tables do not describe (reading them would run past their end)."""
        if self.buffers is not None and self.buffers.generation != self.generation:
            raise ValueError("these fragments' FrameBuffers now hold a later frame: copy what you keep of a frame "
                             "(or give each frame you keep its own FrameBuffers) before rasterizing the next one")

    @property
    def shape(self) -> tuple:
        return self.mask.shape

    @cached_property
    def triangle_id(self) -> np.ndarray:
        self.check_current()
        return self._per_triangle("triangle_id", self.source_triangle)

    @cached_property
    def object_id(self) -> np.ndarray:
        self.check_current()
        return self._per_triangle("object_id", self.source_object)

    @cached_property
    def duv(self):
        if self.jacobian_terms is None:
            return None
        self.check_current()
        h, w = self.shape
        out = allocator(self.buffers)("duv", (h, w, 2, 2))
        _fill_jacobian(self.jacobian_terms.args(), self.uv, out)
        return out

    def _per_triangle(self, name, values) -> np.ndarray:
        out = allocator(self.buffers)(name, self.shape, np.int32)
        _fill_per_triangle(self.raster_triangle, values.astype(np.int32, copy=False), out)
        return out

    def texel_jacobian(self, width: int, height: int, where=None, *, indices=None) -> np.ndarray:
        """Jacobian J in texels per pixel for a W x H texture, (N, 2, 2) for the pixels ``where``
        (default: the covered ones), or for the flat pixel ``indices`` when given: row 0 scaled
        by W, row 1 by H."""
        if self.jacobian_terms is None:
            raise ValueError("these fragments were rasterized with jacobian=False; rasterize again with jacobian=True")
        self.check_current()
        idx = self.pixel_indices(where) if indices is None else np.asarray(indices, dtype=np.int64)
        return gather_jacobian(self.jacobian_terms.args(), self.uv, idx, float(width), float(height))

    def pixel_indices(self, where=None) -> np.ndarray:
        """Flat indices (row-major) of the pixels ``where`` (default: the covered ones)."""
        return np.flatnonzero(self.mask if where is None else where)


@njit(cache=True, parallel=True)
def _fill_per_triangle(tri, values, out):
    """out = values[tri] where tri >= 0, else -1 (`Fragments.triangle_id`, ``object_id``)."""
    h, w = tri.shape
    for r in prange(h):
        for c in range(w):
            t = tri[r, c]
            out[r, c] = values[t] if t >= 0 else -1


@njit(cache=True, inline="always")
def _jacobian_or_zero(terms, uv, p):
    """`uv_jacobian_at` of flat pixel p, or 0 where no triangle covers it (whose -1 indexes no
    row of the tables)."""
    if terms[0][p] < 0:
        return 0.0, 0.0, 0.0, 0.0
    return uv_jacobian_at(terms, uv, p)


@njit(cache=True, parallel=True)
def _fill_jacobian(terms, uv_image, out):
    """The (H, W, 2, 2) uv Jacobian from the terms (`uv_jacobian_at`), 0 where empty."""
    h, w = uv_image.shape[0], uv_image.shape[1]
    uv = uv_image.reshape(-1, 2)
    for r in prange(h):
        for c in range(w):
            out[r, c, 0, 0], out[r, c, 0, 1], out[r, c, 1, 0], out[r, c, 1, 1] = _jacobian_or_zero(terms, uv, np.uint64(r * w + c))


class FrameBuffers:
    """Memory for frames of one size, reused from one frame to the next as a renderer keeps its
    framebuffer: `aliasing.raster.rasterize` and `aliasing.render.render` given ``buffers=``
    write into these arrays instead of allocating new ones (a fresh 1024^2 G-buffer pays the
    page faults of its ~64 MB on first touch, every frame).

    The frame returned lives in this memory: the next frame made with the same buffers
    overwrites it. Copy what you keep, or give each frame you keep its own buffers.
    """

    def __init__(self):
        self._arrays: dict = {}
        #: Frames rasterized into these buffers so far (`Fragments.check_current`).
        self.generation = 0

    def get(self, name: str, shape: tuple, dtype=np.float64) -> np.ndarray:
        """The array ``name`` of this shape and dtype, uninitialised: the one kept from the last
        frame when it matches, else a new one (kept for the next)."""
        a = self._arrays.get(name)
        if a is None or a.shape != tuple(shape) or a.dtype != np.dtype(dtype):
            a = np.empty(shape, dtype=dtype)
            self._arrays[name] = a
        return a

    def holds(self, name: str, shape: tuple, dtype=np.float64) -> bool:
        """Whether the array ``name`` of this shape and dtype is kept (a frame of this size was
        made with these buffers before)."""
        a = self._arrays.get(name)
        return a is not None and a.shape == tuple(shape) and a.dtype == np.dtype(dtype)

    def nbytes(self) -> int:
        return sum(a.nbytes for a in self._arrays.values())


def allocator(buffers: FrameBuffers | None):
    """``get(name, shape, dtype)``: from ``buffers`` when given, else a new uninitialised array."""
    if buffers is not None:
        if not isinstance(buffers, FrameBuffers):
            raise TypeError(f"buffers must be an aliasing.raster.FrameBuffers (or None for new memory), got {type(buffers).__name__}")
        return buffers.get
    return lambda name, shape, dtype=np.float64: np.empty(shape, dtype=dtype)


@njit(cache=True, parallel=True)
def gather_jacobian(terms, uv_image, idx, width, height):
    """J (N, 2, 2) in texels per pixel for flat pixel indices ``idx``: du rows times W, dv rows
    times H; 0 at a pixel no triangle covers."""
    uv = uv_image.reshape(-1, 2)
    out = np.empty((idx.shape[0], 2, 2))
    for k in prange(idx.shape[0]):
        a, b, c, d = _jacobian_or_zero(terms, uv, np.uint64(idx[k]))
        out[k, 0, 0], out[k, 0, 1], out[k, 1, 0], out[k, 1, 1] = texel_jacobian(a, b, c, d, width, height)
    return out


#: Rows per task of `fill_and_index`.
_INDEX_ROWS = 16


def fill_and_index(image, mask, colour, out=None) -> np.ndarray:
    """`fill_uncovered` and ``np.flatnonzero(mask)`` (int64) in one parallel pass over the mask,
    the indices written into ``out`` (at least H W int64, e.g. a `FrameBuffers` array, whose
    first entries are returned; new memory when None). For a one-texture frame: the two apart,
    numpy's index list single-threaded into new memory, took 1.7-1.9 ms of the 1024^2 example
    frame, this pass 0.75-1.05 ms (the 2-core machine)."""
    h, w = mask.shape
    colour = _check_fill(image, mask, colour)
    if out is None:
        out = np.empty(h * w, dtype=np.int64)
    if not (image.shape[2] == 3 and image.flags.c_contiguous and mask.flags.c_contiguous
            and mask.dtype == np.bool_ and out.dtype == np.int64 and out.ndim == 1 and out.size >= h * w):
        # (the pass counts a band's covered pixels by adding the mask's values: bool only)
        _fill(image, mask, colour)
        return np.flatnonzero(mask)
    n = _fill_rgb_and_index(image.reshape(h, w * 3), mask, colour, out)
    return out[:n]


@njit(cache=True, parallel=True)
def _fill_rgb_and_index(rows, mask, colour, out):
    h, w = mask.shape
    n_bands = (h + _INDEX_ROWS - 1) // _INDEX_ROWS
    counts = np.zeros(n_bands + 1, dtype=np.int64)
    for b in prange(n_bands):
        n = 0
        for r in range(b * _INDEX_ROWS, min(h, (b + 1) * _INDEX_ROWS)):
            for c in range(w):
                n += mask[r, c]
        counts[b + 1] = n
    start = np.cumsum(counts)
    c0, c1, c2 = colour[0], colour[1], colour[2]
    for b in prange(n_bands):
        k = start[b]
        for r in range(b * _INDEX_ROWS, min(h, (b + 1) * _INDEX_ROWS)):
            ur = np.uint64(r)
            for c in range(w):
                if mask[r, c]:
                    out[k] = r * w + c
                    k += 1
                else:
                    o = np.uint64(3 * c)
                    rows[ur, o] = c0
                    rows[ur, o + np.uint64(1)] = c1
                    rows[ur, o + np.uint64(2)] = c2
    return start[n_bands]


def _check_fill(image, mask, colour) -> np.ndarray:
    """The fill's colour as float64 (one compiled signature whatever the caller passes), after
    refusing an image that is not (H, W, C) over the mask's pixels or a colour that is not C
    numbers (the kernels do not check bounds)."""
    colour = np.asarray(colour, dtype=np.float64)
    if image.ndim != 3 or image.shape[:2] != mask.shape:
        raise ValueError(f"image {image.shape} must be (H, W, C) with the mask's {mask.shape} rows and columns")
    if colour.shape != (image.shape[2],):
        raise ValueError(f"colour must hold {image.shape[2]} numbers, one per channel of the image, got shape {colour.shape}")
    return colour


def fill_uncovered(image, mask, colour):
    """image[~mask] = colour, in parallel over rows (numpy's broadcast fill of a 1024^2 RGB
    float64 frame was measured at 8 ms, single-threaded); covered pixels are left to the shader.
    A C-ordered RGB image (every frame's) is written through a flat row view with the colour in
    registers and unsigned indices: 0.39 against 0.91 ms for the per-channel loop (the example
    1024^2 frame, 2 cores, paired); any other image per channel."""
    _fill(image, mask, _check_fill(image, mask, colour))


def _fill(image, mask, colour):
    """`fill_uncovered` of arguments `_check_fill` has passed."""
    if image.shape[2] == 3 and image.flags.c_contiguous:
        _fill_rgb(image.reshape(image.shape[0], image.shape[1] * 3), mask, colour)
    else:
        _fill_channels(image, mask, colour)


@njit(cache=True, parallel=True)
def _fill_rgb(rows, mask, colour):
    h, w = mask.shape
    c0, c1, c2 = colour[0], colour[1], colour[2]
    for r in prange(h):
        ur = np.uint64(r)
        for c in range(w):
            if not mask[r, c]:
                o = np.uint64(3 * c)
                rows[ur, o] = c0
                rows[ur, o + np.uint64(1)] = c1
                rows[ur, o + np.uint64(2)] = c2


@njit(cache=True, parallel=True)
def _fill_channels(image, mask, colour):
    h, w = mask.shape
    for r in prange(h):
        for c in range(w):
            if not mask[r, c]:
                for ch in range(image.shape[2]):
                    image[r, c, ch] = colour[ch]


@njit(cache=True, parallel=True)
def gather_rows(values, idx):
    """values.reshape(-1, C)[idx] for flat pixel indices, in parallel (numpy's boolean gather is
    single-threaded and was measured at 18 ms for a 1024^2 uv buffer)."""
    flat = values.reshape(-1, values.shape[-1])
    out = np.empty((idx.shape[0], flat.shape[1]))
    for k in prange(idx.shape[0]):
        for c in range(flat.shape[1]):
            out[k, c] = flat[idx[k], c]
    return out


@njit(cache=True, parallel=True)
def scatter_rows(image, idx, values):
    """image.reshape(-1, C)[idx] = values, in parallel; grey (C = 1) values fill every channel."""
    flat = image.reshape(-1, image.shape[-1])
    nc = flat.shape[1]
    vc = values.shape[1]
    for k in prange(idx.shape[0]):
        for c in range(nc):
            flat[idx[k], c] = values[k, c if c < vc else 0]
