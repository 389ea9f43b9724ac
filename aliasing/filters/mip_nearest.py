"""MIP filtering with the nearest level (GL ``LINEAR_MIPMAP_NEAREST``).

Notes
-----
lambda as for `trilinear` (rho = max(|J e_x|, |J e_y|) by default, bias and clamps applied); the
level d = 0 if lambda <= 1/2, else ceil(lambda + 1/2) - 1, clamped to q = L - 1, is sampled
bilinearly. Cheaper than trilinear, with visible bands where d jumps.

References
----------
.. [1] OpenGL 4.6 core specification, section 8.14.3, equation 8.15.
.. [2] L. Williams, "Pyramidal Parametrics", SIGGRAPH 1983.
"""

from __future__ import annotations

import numpy as np

from aliasing.filters._mip import sample_mip, shade_pixels_mip
from aliasing.filters.descriptor import FilterDescriptor

__all__ = ["sample", "shade_pixels", "DESCRIPTOR"]


def sample(texture, uv, jacobian, *, options=None, diagnostics=None) -> np.ndarray:
    """Nearest-level MIP lookups at uv (N, 2) with Jacobians (N, 2, 2); returns (N, C) float64."""
    return sample_mip(texture, uv, jacobian, options, nearest=True, diagnostics=diagnostics)[0]


def shade_pixels(texture, fragments, idx, image, options, diagnostics=None) -> bool:
    """The renderer's fused pass (`aliasing.filters._mip.shade_pixels_mip`) for this filter;
    False where it does not apply."""
    return shade_pixels_mip(texture, fragments, idx, image, options, nearest=True, diagnostics=diagnostics)


DESCRIPTOR = FilterDescriptor(
    "mip_nearest", sample, reads=frozenset({"footprint", "mip"}), storage="4/3", cost=1.5, diagnostics=("lod", "texels"),
    shade=shade_pixels, compile_group="mip", compile_cost=12.0, citation="OpenGL 4.6 core, section 8.14.3, equation 8.15", summary="GL LINEAR_MIPMAP_NEAREST: nearest MIP level, bilinear in it",
    maps=(()), honours=("lod_bias", "min_lod", "max_lod", "lod_rule", "derivatives", "linear_light"))
