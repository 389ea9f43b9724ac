"""Texture filters, one module each, all with one signature, registered by name.

``sample(texture, uv, jacobian, *, options) -> colours``: uv (N, 2), jacobian (N, 2, 2) in texels
of the base level per pixel ([[du/dx, du/dy], [dv/dx, dv/dy]]), options a `FilterOptions`;
returns linear-light colours (N, C) float64.
"""

from __future__ import annotations

from aliasing.errors import FilterError, suggest
from aliasing.filters import aniso, bilinear, ewa, mip_nearest, point, rip, sat, trilinear
from aliasing.filters.options import FilterOptions

__all__ = ["FILTERS", "FOOTPRINT_FREE", "FUSED_SHADERS", "FUSED_MIP_SHADERS", "get_filter", "FilterOptions", "filter_names"]

FILTERS = {
    "point": point.sample,
    "bilinear": bilinear.sample,
    "mip_nearest": mip_nearest.sample,
    "trilinear": trilinear.sample,
    "rip": rip.sample,
    "aniso": aniso.sample,
    "ewa": ewa.sample,
    "sat": sat.sample,
}


#: Filters that ignore the Jacobian, with their fused shading passes: the renderer computes no
#: Jacobian for them and shades pixels straight from the uv buffer (`_common.PointFilter`).
FUSED_SHADERS = {"point": point.shade_pixels, "bilinear": bilinear.shade_pixels}
FOOTPRINT_FREE = frozenset(FUSED_SHADERS)
#: MIP filters with a fused pass that takes the level of detail from the fragments' Jacobian
#: buffer in place (exact derivatives only); each returns False where it does not apply.
FUSED_MIP_SHADERS = {"trilinear": trilinear.shade_pixels, "mip_nearest": mip_nearest.shade_pixels}


def filter_names() -> list[str]:
    return list(FILTERS)


def get_filter(name: str):
    """The ``sample`` function registered as ``name``; an unknown name lists the valid ones."""
    try:
        return FILTERS[name]
    except (KeyError, TypeError):
        raise FilterError(f"unknown filter {name!r}{suggest(name, FILTERS)}; valid filters: {', '.join(FILTERS)}") from None
