"""Bilinear interpolation (GL ``LINEAR``) of the four texels around (u, v).

Notes
-----
With texel centres at ((i + 0.5)/W, (j + 0.5)/H): x = u W - 0.5, i = floor(x), a = x - i, and
likewise y = v H - 0.5, j, b. Then the notes' formula

    T(u, v) = (1 - a)(1 - b) T[i, j] + a (1 - b) T[i+1, j] + (1 - a) b T[i, j+1] + a b T[i+1, j+1]

with T[i, j] the texel in column i, row j (array ``T[j, i]``), indices wrapped by the texture's wrap
mode. The footprint is ignored. Weights and the sum are computed in float64.

References
----------
.. [1] Texture-mapping notes, "Interpolating RGB Color" (``shared/reference``).
.. [2] OpenGL 4.6 core specification, section 8.14.2, equation (8.11) (LINEAR).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from aliasing.filters._common import texel
from aliasing.filters.descriptor import FilterDescriptor
from aliasing.texture.wrap import texel_coordinate, wrap_index

__all__ = ["sample", "lookup", "bilinear_setup", "bilinear_combine", "DESCRIPTOR"]


@njit(cache=True, inline="always")
def bilinear_setup(u, v, w, h, mode):
    """Wrapped texel indices (i0, i1, j0, j1) and fractions (a, b) of the notes' formula at (u, v)
    in a w x h level; computed once per lookup and shared by all channels."""
    x = texel_coordinate(u, w)
    y = texel_coordinate(v, h)
    fi = math.floor(x)
    fj = math.floor(y)
    i = np.int64(fi)
    j = np.int64(fj)
    return (wrap_index(i, w, mode), wrap_index(i + 1, w, mode),
            wrap_index(j, h, mode), wrap_index(j + 1, h, mode), x - fi, y - fj)


@njit(cache=True, inline="always")
def bilinear_combine(tex, i0, i1, j0, j1, a, b, ch, border):
    """T(u, v) = (1-a)(1-b) T[i,j] + a(1-b) T[i+1,j] + (1-a) b T[i,j+1] + a b T[i+1,j+1]."""
    return ((1.0 - a) * (1.0 - b) * texel(tex, i0, j0, ch, border)
            + a * (1.0 - b) * texel(tex, i1, j0, ch, border)
            + (1.0 - a) * b * texel(tex, i0, j1, ch, border)
            + a * b * texel(tex, i1, j1, ch, border))


@njit(cache=True, inline="always")
def lookup(tex, u, v, mode, border, out):
    """Bilinear sample at (u, v) into ``out`` (C,)."""
    i0, i1, j0, j1, a, b = bilinear_setup(u, v, tex.shape[1], tex.shape[0], mode)
    for ch in range(tex.shape[2]):
        out[ch] = bilinear_combine(tex, i0, i1, j0, j1, a, b, ch, border)


def shade_pixels(texture, fragments, idx, image, options=None, diagnostics=None) -> bool:
    """The renderer's fused pass (`aliasing.filters._fused.shade_pixels`): lookups straight from
    the fragments' uv buffer into the frame."""
    from aliasing.filters import _fused

    _fused.shade_pixels(_fused.BILINEAR, texture, fragments.uv, idx, image)
    return True


def sample(texture, uv, jacobian=None, *, options=None) -> np.ndarray:
    """Bilinearly sample ``texture`` at ``uv`` (N, 2); returns linear-light colours (N, C) float64.

    Examples
    --------
    >>> import numpy as np
    >>> from aliasing.texture import Texture
    >>> t = Texture(np.array([[0.0, 1.0]]), wrap="clamp")
    >>> sample(t, [[0.5, 0.5]], None).ravel().tolist()   # halfway between the two texel centres
    [0.5]
    """
    from aliasing.filters import _fused

    return _fused.sample(_fused.BILINEAR, texture, uv, jacobian)


DESCRIPTOR = FilterDescriptor(
    "bilinear", sample, reads=frozenset(), storage="1", cost=1.0, texels=4.0, shade=shade_pixels, compile_group="footprint-free",
    compile_cost=3.0, citation="OpenGL 4.6 core, section 8.14.2 (LINEAR); the notes' bilinear formula",
    summary="GL LINEAR: the notes' bilinear formula")
