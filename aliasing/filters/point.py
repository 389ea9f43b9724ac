"""Point sampling (GL ``NEAREST``): the texel whose cell contains (u, v).

Notes
-----
i = floor(u W), j = floor(v H), both wrapped by the texture's wrap mode; the footprint is ignored.
This is "texture mapping is point sampling" of the notes' aliasing section.

References
----------
.. [1] OpenGL 4.6 core specification, section 8.14.2, equation (8.10) (NEAREST).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from aliasing.filters._common import check_inputs, fetch

__all__ = ["sample"]


@njit(cache=True, parallel=True)
def _point(tex, uv, mode, border, out):
    h, w, nc = tex.shape
    for k in prange(uv.shape[0]):
        i = np.int64(math.floor(uv[k, 0] * w))
        j = np.int64(math.floor(uv[k, 1] * h))
        for ch in range(nc):
            out[k, ch] = fetch(tex, i, j, ch, mode, border)


def sample(texture, uv, jacobian=None, *, options=None) -> np.ndarray:
    """Point-sample ``texture`` at ``uv`` (N, 2); returns linear-light colours (N, C) float64.

    Examples
    --------
    >>> from aliasing.texture import checkerboard
    >>> sample(checkerboard(4, 2), [[0.1, 0.1], [0.6, 0.1]], None).ravel().tolist()
    [0.0, 0.0, 0.0, 1.0, 1.0, 1.0]
    """
    uv, _ = check_inputs(texture, uv, jacobian)
    out = np.empty((len(uv), texture.channels))
    _point(texture.linear, uv, texture.wrap_code, texture.border_linear, out)
    return out
