"""Trilinear MIP filtering (GL ``LINEAR_MIPMAP_LINEAR``; Williams 1983).

Notes
-----
rho = max(|J e_x|, |J e_y|) (or the ``lod_rule`` chosen), lambda = clamp(log2 rho + bias,
min_lod, max_lod), then clamped to the coarsest level q = L - 1. For lambda <= 0 (magnification)
the base level is sampled bilinearly; otherwise levels d1 = floor(lambda) and d2 = d1 + 1 (clamped
to q) are each sampled bilinearly and blended with weight frac(lambda) (Williams 1983; docs/texture-mapping.md).

References
----------
.. [1] L. Williams, "Pyramidal Parametrics", SIGGRAPH 1983.
.. [2] OpenGL 4.6 core specification, section 8.14.3, equations 8.16-8.17.
.. [3] P. Heckbert, "Survey of Texture Mapping", IEEE CG&A 6(11), 1986 (MIP maps among the prefilters).
"""

from __future__ import annotations

import math

import numpy as np

from aliasing.filters._mip import sample_mip, shade_pixels_mip
from aliasing.filters.descriptor import FilterDescriptor
from aliasing.footprint import UNIT_SQUARE, FootprintShape

__all__ = ["sample", "shade_pixels", "DESCRIPTOR"]


def sample(texture, uv, jacobian, *, options=None, diagnostics=None) -> np.ndarray:
    """Trilinear lookups at uv (N, 2) with Jacobians (N, 2, 2) in texels per pixel; (N, C) float64.

    Examples
    --------
    >>> import numpy as np
    >>> from aliasing.texture import checkerboard
    >>> far = np.array([[[64.0, 0.0], [0.0, 64.0]]])     # 64 texels per pixel: the 4 x 4 level
    >>> sample(checkerboard(256, 8), [[0.3, 0.6]], far).round(6).ravel().tolist()
    [0.5, 0.5, 0.5]
    """
    return sample_mip(texture, uv, jacobian, options, nearest=False, diagnostics=diagnostics)[0]


def shade_pixels(texture, fragments, idx, image, options, diagnostics=None) -> bool:
    """The renderer's fused pass (`aliasing.filters._mip.shade_pixels_mip`) for this filter;
    False where it does not apply."""
    return shade_pixels_mip(texture, fragments, idx, image, options, nearest=False, diagnostics=diagnostics)


def view(texture, uv, jacobian, options) -> FootprintShape:
    """The square of side 2^lambda texels that level lambda's texels stand for, around the lookup."""
    d = {}
    sample(texture, uv, jacobian, options=options, diagnostics=d)
    lam = float(d["lod"][0])
    q = texture.mip(options.linear_light).n_levels - 1
    il = int(math.floor(lam))
    centre = np.asarray(uv, float)[0] * [texture.width, texture.height]
    return FootprintShape("trilinear: square of a MIP level", f"level {lam:.2f} (blends {il} and {min(il + 1, q)})",
                          curves=((centre + UNIT_SQUARE * 2.0 ** lam, "region"),), grid=(il, il), values={"lod": lam})


DESCRIPTOR = FilterDescriptor(
    "trilinear", sample, reads=frozenset({"footprint", "mip"}), storage="4/3", cost=2.0, diagnostics=("lod", "texels"),
    shade=shade_pixels, compile_group="mip", compile_cost=12.0, citation="Williams 1983; OpenGL 4.6 core, section 8.14.3", summary="GL LINEAR_MIPMAP_LINEAR: two levels blended",
    maps=((("lod", "trilinear LOD λ", "viridis"),)), view=view,
    honours=("lod_bias", "min_lod", "max_lod", "lod_rule", "derivatives", "linear_light"))
