"""What the rest of the toolkit knows about a filter: one `FilterDescriptor`, declared in the
filter's own module and registered once (`aliasing.filters.registry`).

The renderer, the planner, studies, the report and the views read everything filter-specific
from it (which pyramids it reads, its storage, its cost, its diagnostics, its fused shading pass),
so a filter, built in or a user's, is one module and one `register_filter` call.

The shading protocol: by default the renderer gathers each covered pixel's uv and Jacobian (in
texels of the base level per pixel), calls ``sample`` and scatters the colours into the frame. A
filter may add a fused pass ``shade(texture, fragments, idx, image, options, diagnostics) -> bool``
that writes ``image`` for the flat pixel indices ``idx`` straight from the fragments' buffers (no
gathered arrays); it returns False, doing nothing, where it does not apply, and the default path
runs instead. Both must give the same colours (the tests check the built-in ones).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

__all__ = ["FilterDescriptor", "READS"]

#: What a filter may read beyond the texture itself: the per-pixel footprint (the Jacobian), the
#: MIP pyramid, the RIP pyramid, the summed-area table.
READS = frozenset({"footprint", "mip", "rip", "sat"})


@dataclass(frozen=True)
class FilterDescriptor:
    """One filter.

    Parameters
    ----------
    name : str
        The name studies, scene files and ``--filter`` use.
    sample : callable
        ``sample(texture, uv, jacobian, *, options=None, diagnostics=None) -> (N, C)`` linear light.
    reads : frozenset
        A subset of `READS`. Without "footprint" the renderer computes no Jacobian for the filter.
    storage : str
        The closed form of its storage against the texture ("1", "4/3", "4", ...), for the report.
    cost : float
        Rough work per covered pixel in bilinear lookups (the planner's expected-cost column).
    diagnostics : tuple
        The per-pixel keys ``sample`` fills in a ``diagnostics`` dict.
    citation : str
        Where its rule comes from (the module docstring has the formula).
    shade : callable or None
        The optional fused pass (see the module docstring).
    texels : float or None
        Texels read per pixel when the filter reports no ``texels`` diagnostic (point 1, bilinear 4).
    maps : tuple
        ``(diagnostic key, title, colour map)`` of the per-pixel maps the report draws for it.
    compile_group, compile_cost : str, float
        Filters whose compiled kernels overlap share a group; the study's first run compiles each
        group once, on one core, groups balanced by their cost in seconds (`aliasing.study.warmup`).
    summary : str
        One line for tables and ``--help``.
    view : callable or None
        ``view(texture, uv (1, 2), jacobian (1, 2, 2), options) -> aliasing.footprint.FootprintShape``:
        what the filter makes of one pixel's footprint, from its own code, for the 3D views' texture
        panels (one panel per filter that has it, in registration order).
    """

    name: str
    sample: Callable
    reads: frozenset = frozenset()
    storage: str = "1"
    cost: float = 1.0
    diagnostics: tuple = ()
    citation: str = ""
    shade: Callable | None = None
    texels: float | None = None
    maps: tuple = ()
    compile_group: str = ""
    compile_cost: float = 5.0
    summary: str = ""
    view: Callable | None = None
    module: str = field(default="", compare=False)

    def __post_init__(self):
        from aliasing.errors import FilterError

        if not isinstance(self.name, str) or not self.name.isidentifier() or self.name == "reference":
            raise FilterError(f"a filter's name must be an identifier other than 'reference', got {self.name!r}")
        if not callable(self.sample):
            raise FilterError(f"filter {self.name!r}: sample must be callable, got {self.sample!r}")
        for key in ("shade", "view"):
            if getattr(self, key) is not None and not callable(getattr(self, key)):
                raise FilterError(f"filter {self.name!r}: {key} must be callable or None, got {getattr(self, key)!r}")
        reads = frozenset(self.reads)
        if not reads <= READS:
            raise FilterError(f"filter {self.name!r}: reads must be a subset of {sorted(READS)}, got {sorted(reads)}")
        object.__setattr__(self, "reads", reads)
        object.__setattr__(self, "compile_group", self.compile_group or self.name)
        object.__setattr__(self, "module", self.module or getattr(self.sample, "__module__", ""))

    @property
    def footprint(self) -> bool:
        """Whether the filter reads the Jacobian (else the renderer computes none for it)."""
        return "footprint" in self.reads

    def storage_bytes(self, texture, options) -> int:
        """Bytes the filter keeps for ``texture``, measured from the arrays it reads."""
        if "rip" in self.reads:
            return texture.rip(options.linear_light).nbytes()
        if "sat" in self.reads:
            return texture.sat().nbytes
        if "mip" in self.reads:
            return texture.mip(options.linear_light).nbytes()
        return texture.nbytes
