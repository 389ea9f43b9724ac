"""`FilterOptions`: the small frozen set of knobs every filter accepts, and `Option`, the one
schema by which both those shared options and a filter's own parameters are declared and checked.

A filter's descriptor (`aliasing.filters.FilterDescriptor`) names the shared options it honours
(``honours``) and declares its own (``options``: `Option` s); a `FilterOptions` carries the values
of both, its own ones in ``params`` and readable as attributes (``options.sigma``).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields, replace

from aliasing.errors import FilterError, suggest

__all__ = ["FilterOptions", "Option", "SHARED_OPTIONS", "SHARED_NAMES", "LOD_RULES", "DERIVATIVE_SOURCES", "MAX_ANISO", "MAX_SUPERSAMPLE"]

LOD_RULES = ("gl", "major", "vulkan")
#: Largest anisotropy honoured: probes and EWA work grow linearly with it.
MAX_ANISO = 1024.0
DERIVATIVE_SOURCES = ("exact", "quad")
#: Largest N of the supersample filter (N^2 lookups per pixel: 4096 at 64).
MAX_SUPERSAMPLE = 64

_TYPES = {bool: "bool", int: "int", float: "float", str: "str"}


def _num(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


@dataclass(frozen=True)
class Option:
    """One option a filter takes: its ``name`` (an identifier), ``type`` (bool, int, float or str),
    ``default``, an inclusive range ``[low, high]`` (numbers; None: unbounded) or ``choices``, and
    ``doc`` (one line, for ``aliasing plan --filter NAME``). ``finite``: infinities are refused
    (NaN always is); ``hint``: a few words a refusal adds after the range, e.g. "GPUs offer 16".

    `check` is the one validation of a value: the type (a bool is not a number; an int is
    accepted for a float and stored as one), finiteness, the range or the choices.
    """

    name: str
    type: type
    default: object
    low: float | None = None
    high: float | None = None
    choices: tuple | None = None
    doc: str = ""
    finite: bool = True
    hint: str = ""

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name.isidentifier() or self.name.startswith("_"):
            raise FilterError(f"an option's name must be an identifier not starting with '_', got {self.name!r}")
        if self.type not in _TYPES:
            raise FilterError(f"option {self.name!r}: type must be one of bool, int, float, str, got {self.type!r}")
        for key in ("low", "high"):
            v = getattr(self, key)
            if v is None:
                continue
            if self.type not in (int, float):
                raise FilterError(f"option {self.name!r}: {key} is for int and float options, not {_TYPES[self.type]}")
            if isinstance(v, bool) or not isinstance(v, numbers.Real) or math.isnan(v):
                raise FilterError(f"option {self.name!r}: {key} must be a number or None, got {v!r}")
        if self.low is not None and self.high is not None and not self.low <= self.high:
            raise FilterError(f"option {self.name!r}: low ({self.low}) must be <= high ({self.high})")
        if self.choices is not None:
            if self.type is bool or isinstance(self.choices, str) or not isinstance(self.choices, (tuple, list)) or not self.choices:
                raise FilterError(f"option {self.name!r}: choices must be a non-empty tuple of {_TYPES[self.type]} values "
                                  f"(not for bool options), got {self.choices!r}")
            object.__setattr__(self, "choices", tuple(self._typed(c, f"option {self.name!r}: a choice") for c in self.choices))
        for key in ("doc", "hint"):
            if not isinstance(getattr(self, key), str):
                raise FilterError(f"option {self.name!r}: {key} must be a string, got {getattr(self, key)!r}")
        object.__setattr__(self, "default", self.check(self.default, f"option {self.name!r}: the default"))

    def _kind(self) -> str:
        return {bool: "true or false", int: "a whole number", float: "a number", str: "a string"}[self.type]

    def _typed(self, value, where: str):
        """``value`` of this option's type (an int widened for a float), else a FilterError."""
        t = self.type
        if t is bool:
            ok = isinstance(value, bool)
        elif t is int:
            ok = isinstance(value, numbers.Integral) and not isinstance(value, bool)
        elif t is float:
            ok = isinstance(value, numbers.Real) and not isinstance(value, bool)
        else:
            ok = isinstance(value, str)
        if not ok:
            raise FilterError(f"{where} must be {self._kind()}{self._range()}{self._hint()}, got {value!r}")
        if t in (int, float):
            value = t(value)
            if t is float and (math.isnan(value) or (self.finite and math.isinf(value))):
                finite = "finite " if math.isinf(value) else ""
                raise FilterError(f"{where} must be a {finite}number{self._range()}{self._hint()}, got {value!r}")
        return value

    def _range(self) -> str:
        if self.choices is not None:
            return ""
        if self.low is not None and self.high is not None:
            return f" in [{_num(self.low)}, {_num(self.high)}]"
        if self.low is not None:
            return f" >= {_num(self.low)}"
        if self.high is not None:
            return f" <= {_num(self.high)}"
        return ""

    def _hint(self) -> str:
        return f" ({self.hint})" if self.hint else ""

    def check(self, value, where: str):
        """``value`` validated and normalised (an int for a float option becomes a float);
        ``where`` is the field's path, e.g. "filters[2].options.sigma". A refusal is a one-line
        FilterError naming ``where``, what is allowed and, for choices, the closest one."""
        raw, value = value, self._typed(value, where)
        if self.choices is not None:
            if value not in self.choices:
                said = ", ".join(map(str, self.choices))
                raise FilterError(f"{where} must be one of {said}, got {value!r}{suggest(value, self.choices)}")
            return value
        if (self.low is not None and value < self.low) or (self.high is not None and value > self.high):
            what = "a whole number" if self.type is int else "a number" if self.low is None or self.high is None else ""
            raise FilterError(f"{where} must be {what + ' ' if what else ''}{self._range().strip()}{self._hint()}, got {raw!r}")
        return value

    def describe(self) -> dict:
        """What ``aliasing plan --filter NAME`` prints of it: name, type, allowed values, default, doc."""
        if self.choices is not None:
            allowed = "one of " + ", ".join(map(str, self.choices))
        elif self.type is bool:
            allowed = "true, false"
        elif self.type is str:
            allowed = "any string"
        else:
            allowed = self._range().strip() or "any"
            if self.type is float and not self.finite:
                allowed += " (infinities allowed)" if allowed != "any" else " number (infinities allowed)"
        default = ("true" if self.default else "false") if self.type is bool else _num(self.default)
        return {"name": self.name, "type": _TYPES[self.type], "allowed": allowed, "default": default, "doc": self.doc}


#: The options every filter may take, in `FilterOptions` field order (a descriptor's ``honours``
#: says which of them its filter reads).
SHARED_OPTIONS = (
    Option("lod_bias", float, 0.0, finite=False, doc="added to the level of detail lambda before clamping (GL TEXTURE_LOD_BIAS)"),
    Option("min_lod", float, 0.0, finite=False, doc="lower clamp of lambda (GL TEXTURE_MIN_LOD); at most max_lod"),
    Option("max_lod", float, 1000.0, finite=False, doc="upper clamp of lambda (GL TEXTURE_MAX_LOD), then the pyramid's coarsest level"),
    Option("max_aniso", float, 16.0, low=1.0, high=MAX_ANISO, hint="GPUs offer 16",
           doc="largest anisotropy ratio honoured (GL MAX_TEXTURE_MAX_ANISOTROPY)"),
    Option("lod_rule", str, "gl", choices=LOD_RULES, doc="how the footprint's scale rho is taken from the Jacobian"),
    Option("derivatives", str, "exact", choices=DERIVATIVE_SOURCES,
           doc="the analytic Jacobian, or 2 x 2 quad differences as GPUs compute them (the renderer's)"),
    Option("linear_light", bool, True, doc="pyramids average linear light (true) or the encoded values (false, the ablation)"),
    Option("supersample", int, 4, low=1, high=MAX_SUPERSAMPLE, hint="lookups per pixel side",
           doc="N of the supersample filter: N x N stratified bilinear lookups per pixel"),
)
SHARED_NAMES = tuple(o.name for o in SHARED_OPTIONS)
_SHARED = {o.name: o for o in SHARED_OPTIONS}


def _check_shared(values: dict, path) -> dict:
    """The shared options in ``values`` checked through `SHARED_OPTIONS` (``path(name)``: the
    field's path in messages), and min_lod <= max_lod."""
    out = {k: _SHARED[k].check(v, path(k)) for k, v in values.items()}
    lo, hi = out.get("min_lod", _SHARED["min_lod"].default), out.get("max_lod", _SHARED["max_lod"].default)
    if lo > hi:
        raise FilterError(f"{path('min_lod')} ({lo}) must be <= max_lod ({hi}); lower min_lod or raise max_lod")
    return out


def _param_pairs(params) -> tuple:
    """``params`` (a mapping or (name, value) pairs) as a sorted tuple of pairs, each name an
    identifier that is no shared option, each value a bool, number or string."""
    items = list(params.items()) if isinstance(params, dict) else list(params)
    seen = {}
    for item in items:
        if not isinstance(item, (tuple, list)) or len(item) != 2:
            raise FilterError(f"FilterOptions params must be (name, value) pairs or a mapping, got {item!r}")
        k, v = item
        if not isinstance(k, str) or not k.isidentifier() or k.startswith("_"):
            raise FilterError(f"a filter option's name must be an identifier not starting with '_', got {k!r}")
        if k in _SHARED:
            raise FilterError(f"filter option {k} is a shared option: set it as FilterOptions({k}=...), not in params")
        if k in seen:
            raise FilterError(f"filter option {k} is given twice in params")
        if not isinstance(v, (bool, numbers.Real, str)) or (isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isnan(v)):
            raise FilterError(f"filter option {k} must be true/false, a number (not NaN) or a string, got {v!r}")
        seen[k] = v if isinstance(v, (bool, str, int, float)) else int(v) if isinstance(v, numbers.Integral) else float(v)
    return tuple(sorted(seen.items()))


@dataclass(frozen=True)
class FilterOptions:
    """Options shared by the filters (pbrt-v4 ``MIPMapFilterOptions`` in spirit).

    Parameters
    ----------
    lod_bias : float
        Added to the level of detail lambda before clamping (GL ``TEXTURE_LOD_BIAS``).
    min_lod, max_lod : float
        Clamp of lambda (GL ``TEXTURE_MIN_LOD`` / ``TEXTURE_MAX_LOD``); max_lod is further clamped to
        the pyramid's coarsest level.
    max_aniso : float
        Largest anisotropy ratio honoured by anisotropic filters (GL ``MAX_TEXTURE_MAX_ANISOTROPY``).
    lod_rule : {"gl", "major", "vulkan"}
        How the footprint's scale rho is taken from the Jacobian.
    derivatives : {"exact", "quad"}
        The analytic Jacobian, or 2 x 2 quad finite differences as GPUs compute them. Honoured by
        the renderer, which computes the Jacobian; ``sample`` filters the Jacobian it is given.
    linear_light : bool
        Pyramids average linear light (True, correct) or the encoded values (False, the ablation).
    supersample : int
        N of the ``supersample`` filter: N x N stratified bilinear lookups per pixel (1 to
        ``MAX_SUPERSAMPLE``).
    params : tuple
        A filter's own options (its descriptor's ``options``): sorted (name, value) pairs, read
        as attributes (``options.sigma``). `from_mapping` with the descriptor, or `for_filter`,
        fills in the declared defaults.

    Every value is checked through `SHARED_OPTIONS` (`Option.check`). A study or scene file that
    sets a shared option its filter does not honour (descriptor ``honours``) away from its
    default is refused (`aliasing.methods.check_options`); ``sample`` itself ignores what it
    does not read.
    """

    lod_bias: float = 0.0
    min_lod: float = 0.0
    max_lod: float = 1000.0
    max_aniso: float = 16.0
    lod_rule: str = "gl"
    derivatives: str = "exact"
    linear_light: bool = True
    supersample: int = 4
    params: tuple = ()

    def __post_init__(self):
        checked = _check_shared({n: getattr(self, n) for n in SHARED_NAMES}, lambda n: f"filter option {n}")
        for name, v in checked.items():
            object.__setattr__(self, name, v)
        object.__setattr__(self, "params", _param_pairs(self.params))

    def __getattr__(self, name):
        # only reached for names that are no field: a filter's own options
        if name.startswith("__"):
            raise AttributeError(name)
        params = self.__dict__.get("params", ())
        for k, v in params:
            if k == name:
                return v
        own = [k for k, _ in params]
        raise AttributeError(f"FilterOptions has no option {name!r}{suggest(name, [*SHARED_NAMES, *own])}; the filter's own options "
                             f"here: {', '.join(own) or 'none'} (declare it as an Option in the descriptor's options)")

    @classmethod
    def from_mapping(cls, values: dict, where: str = "filter options", descriptor=None) -> "FilterOptions":
        """Options from a scene or study table: the shared ones and, with ``descriptor`` (a
        `FilterDescriptor`), the filter's own (defaults filled in), each checked by its `Option`
        with ``where.NAME`` in the message; unknown keys are refused with a did-you-mean over both."""
        own = {o.name: o for o in (descriptor.options if descriptor is not None else ())}
        for key in values:
            if key not in _SHARED and key not in own:
                names = [*SHARED_NAMES, *own]
                mine = f"; {descriptor.name}'s own: {', '.join(own)}" if own else ""
                raise FilterError(f"{where}: unknown option {key!r}{suggest(key, names)}; valid options: {', '.join(SHARED_NAMES)}{mine}")
        shared = _check_shared({k: v for k, v in values.items() if k in _SHARED}, lambda n: f"{where}.{n}")
        params = {k: (o.check(values[k], f"{where}.{k}") if k in values else o.default) for k, o in own.items()}
        return cls(**shared, params=tuple(params.items()))

    def for_filter(self, descriptor, where: str = "options", *, strict: bool = True) -> "FilterOptions":
        """These options as ``descriptor``'s filter reads them: its declared options present (the
        defaults where unset), each value checked by its `Option`; an option it does not declare
        is refused, naming the ones it does (dropped instead with ``strict=False``)."""
        own = {o.name: o for o in descriptor.options}
        given = dict(self.params)
        extra = [k for k in given if k not in own]
        if extra and not strict:
            given = {k: v for k, v in given.items() if k in own}
        elif extra:
            raise FilterError(f"{where}: {descriptor.name} has no option {', '.join(map(repr, extra))}{suggest(extra[0], own)}; "
                              f"its own options: {', '.join(own) or 'none'}; remove it")
        if not own:
            return replace(self, params=()) if self.params else self
        params = _param_pairs({k: (o.check(given[k], f"{where}.{k}") if k in given else o.default) for k, o in own.items()})
        return self if params == self.params else replace(self, params=params)

    def non_defaults(self, descriptor=None) -> dict:
        """{name: value} of the shared options away from their defaults, then of the own ones
        away from ``descriptor``'s declared defaults (every own one without a descriptor)."""
        out = {n: getattr(self, n) for n in SHARED_NAMES if getattr(self, n) != _SHARED[n].default}
        defaults = {o.name: o.default for o in (descriptor.options if descriptor is not None else ())}
        out.update({k: v for k, v in self.params if k not in defaults or defaults[k] != v})
        return out

    def __str__(self) -> str:
        # exactly the former form when there are no params: results, baselines and cache keys compare on it
        shared = ", ".join(f"{n}={getattr(self, n)}" for n in SHARED_NAMES)
        own = "".join(f", {k}={v!r}" for k, v in self.params)
        return f"FilterOptions({shared}{own})"


if tuple((f.name, f.default) for f in fields(FilterOptions))[:-1] != tuple((o.name, o.default) for o in SHARED_OPTIONS):
    raise RuntimeError("FilterOptions' fields and SHARED_OPTIONS disagree: declare each shared option in both, in the same order")
