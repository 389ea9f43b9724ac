"""Bilinear interpolation (GL ``LINEAR``) of the four texels around (u, v).

Notes
-----
With texel centres at ((i + 0.5)/W, (j + 0.5)/H): x = u W - 0.5, i = floor(x), a = x - i, and
likewise y = v H - 0.5, j, b. Then the bilinear formula (docs/texture-mapping.md)

    T(u, v) = (1 - a)(1 - b) T[i, j] + a (1 - b) T[i+1, j] + (1 - a) b T[i, j+1] + a b T[i+1, j+1]

with T[i, j] the texel in column i, row j (array ``T[j, i]``), indices wrapped by the texture's wrap
mode. The footprint is ignored. Weights and the sum are computed in float64.

References
----------
.. [1] P. Heckbert, "Fundamentals of Texture Mapping and Image Warping", M.S. thesis, UC Berkeley, 1989
   (reconstruction filters).
.. [2] OpenGL 4.6 core specification, section 8.14.2, equation (8.11) (LINEAR).
"""

from __future__ import annotations

import numpy as np

from aliasing.filters import _fused
from aliasing.filters._common import bilinear_combine, bilinear_setup
from aliasing.filters._common import bilinear_lookup as lookup
from aliasing.filters.descriptor import FilterDescriptor

__all__ = ["sample", "lookup", "bilinear_setup", "bilinear_combine", "DESCRIPTOR"]


def shade_pixels(texture, fragments, idx, image, options=None, diagnostics=None) -> bool:
    """The renderer's fused pass (`aliasing.filters._fused.shade_pixels`): lookups straight from
    the fragments' uv buffer into the frame."""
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
    return _fused.sample(_fused.BILINEAR, texture, uv, jacobian)


DESCRIPTOR = FilterDescriptor(
    "bilinear", sample, reads=frozenset(), storage="1", cost=1.0, texels=4.0, shade=shade_pixels, compile_group="footprint-free",
    compile_cost=3.0, citation="OpenGL 4.6 core, section 8.14.2 (LINEAR); docs/texture-mapping.md",
    summary="GL LINEAR: the bilinear formula", honours=())
