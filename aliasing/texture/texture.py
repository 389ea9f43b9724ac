"""`Texture`: an image array T[row, col, channel] with its colour encoding and wrap mode."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from aliasing.errors import TextureError, suggest
from aliasing.limits import MAX_COLOUR, MAX_TEXTURE_SIDE
from aliasing.texture.colour_space import ENCODINGS, decode
from aliasing.texture.wrap import WRAP_MODES, wrap_code

__all__ = ["Texture", "MAX_TEXTURE_SIDE"]



@dataclass(frozen=True, eq=False)
class Texture:
    """A texture image and how to read it.

    Parameters
    ----------
    data : array (H, W) or (H, W, C), C in 1..4
        Texel values as stored, in the given ``encoding``; integer arrays are scaled from their full
        range to [0, 1]. Row 0 is v = 0, column 0 is u = 0 (docs/texture-mapping.md).
    encoding : {"linear", "srgb"}
        How ``data`` is encoded. Filters work in linear light: ``linear`` holds the decoded texels
        (float32), decoded once here through colour-science.
    wrap : {"repeat", "mirror", "clamp", "border"}
    border : sequence of C floats
        Linear-light colour returned outside the texture for ``wrap="border"``.
    analytic : CheckerSpec or None
        The continuous pattern the texels sample, when known (set by `checkerboard`): the
        ground-truth reference integrates it instead of the texels.

    Domain and range: ``linear`` is float32, finite; nothing is clipped (HDR values stay).

    A texture is a value: it keeps its own copy of ``data`` (editing the array it was made from
    changes nothing), and what it builds from its texels and keeps (pyramids, `frame_texels`) is
    built once. Make a new texture for new texels: ``data``, ``linear`` and `frame_texels`' arrays
    are read-only (``flags.writeable`` False), so that a write into them, which would poison every
    later frame and the pyramids built before it, raises instead.
    """

    data: np.ndarray
    encoding: str = "linear"
    wrap: str = "repeat"
    border: tuple = (0.0, 0.0, 0.0, 0.0)
    analytic: object = None
    linear: np.ndarray = field(init=False, repr=False)
    _pyramids: dict = field(init=False, repr=False, default_factory=dict)
    _frame: list = field(init=False, repr=False, default_factory=list)
    _range: list = field(init=False, repr=False, default_factory=list)

    def __post_init__(self):
        a = np.asarray(self.data)
        if a.dtype.kind not in "uif" or a.dtype == bool:
            raise TextureError(f"texture data must be numeric, got dtype {a.dtype}")
        if a.ndim == 2:
            a = a[:, :, None]
        if a.ndim != 3 or not 1 <= a.shape[2] <= 4:
            raise TextureError(f"texture data must have shape (H, W) or (H, W, C) with C in 1..4, got {a.shape}")
        h, w, c = a.shape
        if h < 1 or w < 1:
            raise TextureError(f"texture must have at least one texel, got {w} x {h}")
        if max(h, w) > MAX_TEXTURE_SIDE:
            raise TextureError(f"texture sides must be <= {MAX_TEXTURE_SIDE} texels, got {w} x {h}")
        if a.dtype.kind in "ui":
            a = a.astype(np.float64) / np.iinfo(a.dtype).max
        elif a is self.data or not a.flags.owndata:
            # a value: what is built from it (pyramids, frame texels) cannot go stale; any array
            # that is not new memory made here (the caller's array, a view, a memoryview's, a
            # memmap's) is copied
            a = a.copy()
        if not np.all(np.isfinite(a)):
            raise TextureError("texture data holds NaN or inf texels; every texel must be finite")
        if np.max(np.abs(a)) > MAX_COLOUR:
            raise TextureError(f"texture data holds texels beyond +-{MAX_COLOUR:g} (float32 frames and metrics would overflow); "
                               f"scale the texture down")
        if self.encoding not in ENCODINGS:
            raise TextureError(
                f"texture encoding must be one of {', '.join(ENCODINGS)}, got {self.encoding!r}{suggest(self.encoding, ENCODINGS)}"
            )
        if self.wrap not in WRAP_MODES:
            raise TextureError(
                f"texture wrap must be one of {', '.join(WRAP_MODES)}, got {self.wrap!r}{suggest(self.wrap, WRAP_MODES)}"
            )
        border = np.asarray(self.border, dtype=np.float64).ravel()
        if border.size == 1:
            border = np.repeat(border, c)
        if border.size < c or not np.all(np.isfinite(border)) or np.max(np.abs(border)) > MAX_COLOUR:
            raise TextureError(f"texture border must be {c} finite numbers within +-{MAX_COLOUR:g} (one per channel), got {self.border!r}")
        lin = np.ascontiguousarray(decode(a, self.encoding), dtype=np.float32)
        a.flags.writeable = False  # (a is this texture's own memory: made or copied above)
        lin.flags.writeable = False
        object.__setattr__(self, "data", a)
        object.__setattr__(self, "border", tuple(float(x) for x in border[:c]))
        object.__setattr__(self, "linear", lin)

    @property
    def width(self) -> int:
        return self.data.shape[1]

    @property
    def height(self) -> int:
        return self.data.shape[0]

    @property
    def channels(self) -> int:
        return self.data.shape[2]

    @property
    def wrap_code(self) -> int:
        return wrap_code(self.wrap)

    @property
    def border_linear(self) -> np.ndarray:
        return np.asarray(self.border, dtype=np.float64)

    @property
    def cell_counts(self) -> tuple:
        """(n_u, n_v): cells of the piecewise-constant pattern per texture along u and v (the
        shape of `cells`): the analytic checker's checks, else the texels (W, H). A pixel is
        under-sampled when a cell is narrower than it (`aliasing.metrics.undersampled_mask`)."""
        if self.analytic is None:
            return self.width, self.height
        return tuple(int(n) for n in self.analytic.checks)

    def cells(self) -> np.ndarray:
        """The piecewise-constant pattern (rows, cols, C) in linear light that this texture
        stands for: the analytic checker's n_v x n_u checks when known, else the texels."""
        if self.analytic is None:
            return self.linear.astype(np.float64)
        nu, nv = self.analytic.checks
        j, i = np.mgrid[0:nv, 0:nu]
        colours = decode(self.analytic.colors, self.encoding)
        c = colours[(i + j) % 2]
        return np.ascontiguousarray(c[..., : self.channels] if c.shape[-1] >= self.channels else np.repeat(c[..., :1], self.channels, -1))

    def frame_texels(self) -> tuple:
        """(texels (H, W, 3) float32, border (3,) float64): the linear-light texels and border
        colour as a frame shows them, channel c of a C-channel texture where c < C, else channel 0
        (grey repeats into RGB, alpha is dropped, as `aliasing.raster.fragments.scatter_rows`
        writes any filter's colours). An RGB texture's own arrays; any other made once and kept
        with the texture. The footprint-free filters' frames read these, so their loops run with
        3 channels as a constant (`aliasing.filters._fused`)."""
        if not self._frame:
            pick = [c if c < self.channels else 0 for c in range(3)]
            texels = self.linear if self.channels == 3 else np.ascontiguousarray(self.linear[:, :, pick])
            texels.flags.writeable = False  # (one array type for the kernels reading it, whatever the channels)
            self._frame.extend([texels, self.border_linear[pick]])
        return self._frame[0], self._frame[1]

    def texel_range(self) -> tuple:
        """(lo (C,), hi (C,)) float64: the least and largest linear-light texel of each channel, the
        border colour included under ``wrap="border"``: the range any filter's value lies in
        (made once, kept)."""
        if not self._range:
            lo = self.linear.min(axis=(0, 1)).astype(np.float64)
            hi = self.linear.max(axis=(0, 1)).astype(np.float64)
            if self.wrap == "border":
                lo, hi = np.minimum(lo, self.border_linear), np.maximum(hi, self.border_linear)
            self._range.extend([lo, hi])
        return self._range[0], self._range[1]

    @property
    def nbytes(self) -> int:
        """Bytes of the linear-light texels the filters read."""
        return int(self.linear.nbytes)

    def mip(self, linear_light: bool = True):
        """This texture's `MipPyramid` (levels built lazily, kept with the texture)."""
        from aliasing.texture.pyramid import MipPyramid

        key = ("mip", bool(linear_light))
        if key not in self._pyramids:
            self._pyramids[key] = MipPyramid(self, linear_light)
        return self._pyramids[key]

    def rip(self, linear_light: bool = True):
        """This texture's `RipPyramid` (levels built lazily, kept with the texture)."""
        from aliasing.texture.pyramid import RipPyramid

        key = ("rip", bool(linear_light))
        if key not in self._pyramids:
            self._pyramids[key] = RipPyramid(self, linear_light)
        return self._pyramids[key]

    def sat(self):
        """This texture's `SummedAreaTable` (built once, kept with the texture)."""
        from aliasing.texture.sat import SummedAreaTable

        key = ("sat", self.wrap)
        if key not in self._pyramids:
            self._pyramids[key] = SummedAreaTable(self)
        return self._pyramids[key]

    def built(self) -> dict:
        """What has been built for this texture so far: ``{"mip_levels", "rip_levels",
        "sat_tables"}`` counts (the renderer's stage counters)."""
        out = {"mip_levels": 0, "rip_levels": 0, "sat_tables": 0}
        for key, p in self._pyramids.items():
            if key[0] == "sat":
                out["sat_tables"] += 1
            else:
                out[f"{key[0]}_levels"] += len(p.built_keys())
        return out

    def with_wrap(self, wrap: str) -> "Texture":
        """The same texels with another wrap mode."""
        return Texture(self.data, self.encoding, wrap, self.border, self.analytic)
