"""Texture filters, one module each, all with one signature, registered by name.

``sample(texture, uv, jacobian, *, options) -> colours``: uv (N, 2), jacobian (N, 2, 2) in texels
of the base level per pixel ([[du/dx, du/dy], [dv/dx, dv/dy]]), options a `FilterOptions`;
returns linear-light colours (N, C) float64. What the rest of the toolkit knows about each filter
is its `FilterDescriptor`, declared in the filter's module (`DESCRIPTOR`) and registered here;
filters from other packages register through the ``aliasing.filters`` entry-point group or
`register_filter` (`aliasing.filters.registry`).
"""

from __future__ import annotations

from aliasing.filters import aniso, bilinear, ewa, mip_nearest, point, rip, sat, supersample, trilinear
from aliasing.filters.descriptor import FilterDescriptor
from aliasing.filters.options import FilterOptions, Option
from aliasing.filters.registry import descriptors, filter_names, get_descriptor, register_filter, unregister_filter

__all__ = ["FilterDescriptor", "FilterOptions", "Option", "get_filter", "get_descriptor", "filter_names", "descriptors", "register_filter",
           "unregister_filter", "DEFAULT_MIP", "DEFAULT_FILTER", "PLAIN_FILTER",
           "UNFILTERED"]

for _module in (point, bilinear, mip_nearest, trilinear, rip, aniso, ewa, sat, supersample):
    register_filter(_module.DESCRIPTOR, builtin=True)

#: The MIP filter the report's perspective and linear-light figures use (the GPU default).
DEFAULT_MIP = "trilinear"
#: The filter a scene uses when it names none (and a study's scenario scene before a method is chosen).
DEFAULT_FILTER = "bilinear"
#: Plain reconstruction without a prefilter: what frames made elsewhere are checked for alignment
#: against (`aliasing.alignment`) and scored frames are planned with.
PLAIN_FILTER = "bilinear"
#: No reconstruction and no prefilter: the most aliased frame of a scene (one bracket of the
#: alignment check's ceiling, `aliasing.alignment`).
UNFILTERED = "point"


def get_filter(name: str):
    """The ``sample`` function registered as ``name``; an unknown name lists the valid ones."""
    return get_descriptor(name).sample
