"""Point sampling (GL ``NEAREST``): the texel whose cell contains (u, v).

Notes
-----
i = floor(u W), j = floor(v H), both wrapped by the texture's wrap mode; the footprint is ignored.
It reconstructs nothing and prefilters nothing: the aliasing case (Crow 1984).

References
----------
.. [1] OpenGL 4.6 core specification, section 8.14.2, equation (8.10) (NEAREST).
"""

from __future__ import annotations

import numpy as np

from aliasing.filters import _fused
from aliasing.filters._common import point_lookup as lookup
from aliasing.filters.descriptor import FilterDescriptor

__all__ = ["sample", "lookup", "DESCRIPTOR"]


def shade_pixels(texture, fragments, idx, image, options=None, diagnostics=None) -> bool:
    """The renderer's fused pass (`aliasing.filters._fused.shade_pixels`): lookups straight from
    the fragments' uv buffer into the frame."""
    _fused.shade_pixels(_fused.POINT, texture, fragments.uv, idx, image)
    return True


def sample(texture, uv, jacobian=None, *, options=None) -> np.ndarray:
    """Point-sample ``texture`` at ``uv`` (N, 2); returns linear-light colours (N, C) float64.

    Examples
    --------
    >>> from aliasing.texture import checkerboard
    >>> sample(checkerboard(4, 2), [[0.1, 0.1], [0.6, 0.1]], None).ravel().tolist()
    [0.0, 0.0, 0.0, 1.0, 1.0, 1.0]
    """
    return _fused.sample(_fused.POINT, texture, uv, jacobian)


DESCRIPTOR = FilterDescriptor(
    "point", sample, reads=frozenset(), storage="1", cost=0.3, texels=1.0, shade=shade_pixels, compile_group="footprint-free",
    compile_cost=3.0, citation="OpenGL 4.6 core, section 8.14.2 (NEAREST)", summary="GL NEAREST: the texel containing (u, v)", honours=())
