"""Supersampling: the average of N x N stratified bilinear lookups spread over the pixel.

Notes
-----
The pixel [c, c+1) x [r, r+1) is cut into N x N equal cells and the texture is looked up
bilinearly (`aliasing.filters.bilinear`) at each cell's centre,

    o_k = (k + 1/2) / N - 1/2,   k = 0 .. N - 1,
    (u, v)_ij = (u, v) + (J (o_i, o_j)^T) / (W, H),     colour = (1 / N^2) sum_ij T_bilinear((u, v)_ij),

with J the pixel's Jacobian in texels per pixel (x along columns, y along rows) and (u, v) the
pixel centre's. The sub-sample positions follow the first-order (affine) map of the pixel's
footprint, which departs from the exact perspective map by second-order terms only
(a fraction J'/J of a pixel per pixel; the reference integrates the exact map). N is the filter
option ``supersample`` (default 4: 16 lookups). This is the brute-force curve "what accuracy
costs in time" is measured against: its error falls as 1/N for edges and its time grows as N^2,
while the prefiltering filters pay a constant.

References
----------
.. [1] Crow, F. C. "The aliasing problem in computer-generated shaded images", CACM 20(11), 1977
       (supersampling as the remedy of last resort).
.. [2] Mitchell, D. P. "Generating antialiased images at low sampling densities", SIGGRAPH 1987
       (stratified sample placement).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from aliasing.filters._common import bilinear_lookup, check_inputs
from aliasing.filters.descriptor import FilterDescriptor
from aliasing.filters.options import FilterOptions

__all__ = ["sample", "DESCRIPTOR", "offsets"]


def offsets(n: int) -> np.ndarray:
    """The stratified offsets o_k = (k + 1/2)/N - 1/2 in pixels, k = 0 .. N - 1.

    Examples
    --------
    >>> offsets(2).tolist()
    [-0.25, 0.25]
    """
    return (np.arange(n) + 0.5) / n - 0.5


@njit(cache=True, parallel=True)
def _kernel(tex, uv, jac, offs, w, h, mode, border, out):
    n = offs.shape[0]
    nc = tex.shape[2]
    inv = 1.0 / (n * n)
    for k in prange(uv.shape[0]):
        tmp = np.empty(nc)
        acc = np.zeros(nc)
        for j in range(n):
            oy = offs[j]
            for i in range(n):
                ox = offs[i]
                u = uv[k, 0] + (jac[k, 0, 0] * ox + jac[k, 0, 1] * oy) / w
                v = uv[k, 1] + (jac[k, 1, 0] * ox + jac[k, 1, 1] * oy) / h
                bilinear_lookup(tex, u, v, mode, border, tmp)
                for ch in range(nc):
                    acc[ch] += tmp[ch]
        for ch in range(nc):
            out[k, ch] = acc[ch] * inv


def sample(texture, uv, jacobian, *, options=None, diagnostics=None) -> np.ndarray:
    """The mean of N x N bilinear lookups over each pixel (uv (N, 2), Jacobians (N, 2, 2) in
    texels per pixel); linear-light colours (N, C) float64. ``diagnostics``, if a dict, receives
    ``texels`` (4 N^2 per pixel, the texels the lookups read).

    Examples
    --------
    >>> import numpy as np
    >>> from aliasing.texture import Texture
    >>> t = Texture(np.array([[0.0, 1.0]]), wrap="repeat")   # two texels, 0 and 1
    >>> j = np.array([[[2.0, 0.0], [0.0, 1.0]]])             # the pixel spans both texels along u
    >>> round(float(sample(t, [[0.5, 0.5]], j, options=FilterOptions(supersample=8))[0, 0]), 6)
    0.5
    """
    options = options or FilterOptions()
    uv, jac = check_inputs(texture, uv, jacobian)
    n = options.supersample
    out = np.empty((len(uv), texture.channels))
    _kernel(texture.linear, uv, jac, offsets(n), float(texture.width), float(texture.height), texture.wrap_code,
            texture.border_linear, out)
    if diagnostics is not None:
        diagnostics.update(texels=np.full(len(uv), 4.0 * n * n))
    return out


DESCRIPTOR = FilterDescriptor(
    "supersample", sample, reads=frozenset({"footprint"}), storage="1", cost=16.0, diagnostics=("texels",), compile_cost=3.0,
    citation="Crow 1977; Mitchell 1987 (stratified sampling)",
    summary="brute force: the mean of N x N stratified bilinear lookups over the pixel (N: option supersample)",
    honours=("derivatives", "supersample"))
