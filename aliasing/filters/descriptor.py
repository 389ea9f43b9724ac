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

import math
from dataclasses import dataclass, field
from typing import Callable

from aliasing.errors import FilterError, suggest
from aliasing.filters.options import SHARED_NAMES, FilterOptions, Option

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
        The per-pixel keys ``sample`` fills in a ``diagnostics`` dict. A study reads two of them:
        ``lod`` (the level of detail lambda; ``lod_u`` for a RIP filter) for the row's
        ``mean_lod`` (NaN without one) and ``texels`` (texels read) for ``texels_per_pixel``
        (else the descriptor's ``texels``); ``maps`` may draw any of them.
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
    honours : tuple of str or None
        The shared options (`aliasing.filters.options.SHARED_OPTIONS`) the filter reads;
        a study or scene file setting any other away from its default is refused. None (the
        default, for filters written before it existed): all of them.
    options : tuple of Option
        The filter's own options (`aliasing.filters.options.Option`), e.g. a kernel width
        ``Option("sigma", float, 1.0, low=0.1, high=4)``: set in ``options = { sigma = 0.5 }``
        of a study's ``[[filters]]`` or a scene's ``[render]``, checked there, read by ``sample``
        as ``options.sigma``.

    Made, a descriptor is checked: field types, ``reads`` against ``storage`` (MIP storage "4/3"
    needs "mip", RIP "4" needs "rip", "1" reads no pyramid or table), the options' names.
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
    honours: tuple | None = None
    options: tuple = ()
    module: str = field(default="", compare=False)

    def __post_init__(self):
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
        self._check_fields()
        self._check_storage()
        self._check_options()
        object.__setattr__(self, "compile_group", self.compile_group or self.name)
        object.__setattr__(self, "module", self.module or getattr(self.sample, "__module__", ""))

    def _check_fields(self):
        def fail(key, want):
            raise FilterError(f"filter {self.name!r}: {key} must be {want}, got {getattr(self, key)!r}")

        def number(v, allow_none=False):
            if v is None:
                return allow_none
            return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0

        for key in ("storage", "citation", "summary", "compile_group"):
            if not isinstance(getattr(self, key), str):
                fail(key, "a string")
        if not self.storage.strip():
            fail("storage", 'the closed form of its storage against the texture ("1", "4/3", "4", ...)')
        for key, none in (("cost", False), ("compile_cost", False), ("texels", True)):
            if not number(getattr(self, key), none):
                fail(key, "a finite number >= 0" + (" or None" if none else ""))
        if isinstance(self.diagnostics, str) or not isinstance(self.diagnostics, (tuple, list)) \
                or not all(isinstance(d, str) and d for d in self.diagnostics):
            fail("diagnostics", "a tuple of the diagnostic keys sample fills (strings)")
        object.__setattr__(self, "diagnostics", tuple(self.diagnostics))
        maps = self.maps
        if isinstance(maps, str) or not isinstance(maps, (tuple, list)) or not all(
                isinstance(m, (tuple, list)) and len(m) == 3 and all(isinstance(x, str) for x in m) for m in maps):
            fail("maps", "a tuple of (diagnostic key, title, colour map) string triples")
        object.__setattr__(self, "maps", tuple(tuple(m) for m in maps))
        for key, _, _ in self.maps:
            if key not in self.diagnostics:
                raise FilterError(f"filter {self.name!r}: maps draws {key!r}, which is not one of its diagnostics "
                                  f"({', '.join(self.diagnostics) or 'none'}); add it to diagnostics or drop the map")

    def _check_storage(self):
        # the report's storage column is this closed form; the measured bytes come from what it reads
        tables = sorted(self.reads & {"mip", "rip", "sat"})
        need = {"4/3": ["mip"], "4": ["rip"], "1": []}.get(self.storage.strip())
        if need is None:
            return
        ok = tables == need or (need == ["rip"] and tables == ["mip", "rip"])
        if not ok:
            what = {"4/3": "MIP storage \"4/3\" needs reads to hold \"mip\" (and no rip or sat)",
                    "4": "RIP storage \"4\" needs reads to hold \"rip\" (and no sat)",
                    "1": "storage \"1\" (the texture alone) reads no mip, rip or sat"}[self.storage.strip()]
            raise FilterError(f"filter {self.name!r}: {what}, but reads is {sorted(self.reads)}; "
                              f"make storage and reads agree")

    def _check_options(self):
        if self.honours is None:
            object.__setattr__(self, "honours", SHARED_NAMES)
        if isinstance(self.honours, str) or not isinstance(self.honours, (tuple, list, frozenset, set)):
            raise FilterError(f"filter {self.name!r}: honours must be a tuple of shared option names ({', '.join(SHARED_NAMES)}), "
                              f"got {self.honours!r}")
        for n in self.honours:
            if n not in SHARED_NAMES:
                raise FilterError(f"filter {self.name!r}: honours names {n!r}, which is no shared option{suggest(n, SHARED_NAMES)}; "
                                  f"valid: {', '.join(SHARED_NAMES)} (declare a filter's own option in options)")
        object.__setattr__(self, "honours", tuple(n for n in SHARED_NAMES if n in set(self.honours)))
        if isinstance(self.options, Option) or not isinstance(self.options, (tuple, list)):
            raise FilterError(f"filter {self.name!r}: options must be a tuple of aliasing.filters.options.Option, got {self.options!r}")
        seen = set()
        for o in self.options:
            if not isinstance(o, Option):
                raise FilterError(f"filter {self.name!r}: options must hold aliasing.filters.options.Option values, got {o!r}")
            if o.name in SHARED_NAMES:
                raise FilterError(f"filter {self.name!r}: its option {o.name!r} is a shared option; name it "
                                  f"in honours instead, or give it another name")
            if o.name in seen:
                raise FilterError(f"filter {self.name!r}: declares the option {o.name!r} twice")
            seen.add(o.name)
        object.__setattr__(self, "options", tuple(self.options))

    @property
    def footprint(self) -> bool:
        """Whether the filter reads the Jacobian (else the renderer computes none for it)."""
        return "footprint" in self.reads

    def storage_bytes(self, texture, options=None) -> int:
        """Bytes the filter keeps for ``texture``, measured from the arrays it reads (``options``
        None: the defaults)."""
        if options is None:
            options = FilterOptions()
        if "rip" in self.reads:
            return texture.rip(options.linear_light).nbytes()
        if "sat" in self.reads:
            return texture.sat().nbytes
        if "mip" in self.reads:
            return texture.mip(options.linear_light).nbytes()
        return texture.nbytes
