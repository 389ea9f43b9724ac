"""Methods: everything that turns a scene into a `Frame` (`aliasing.frame`), in one registry.

A method is named by one string, the name studies, scene files, ``--filter``, results tables and
``aliasing check`` use:

- a registered filter (`aliasing.filters.registry`: ``point``, ``trilinear``, ``supersample``, a
  user's plug-in ...), shaded by this project from its own rasterization;
- ``reference``: the ground truth (`aliasing.reference`);
- a peer, ``PREFIX:MODE``: another implementation drawing the same scene (same meshes, camera,
  textures), one `aliasing.peers.base.PeerFamily` per prefix: ``gl:`` (OpenGL on Mesa
  llvmpipe), ``oiio:`` (OpenImageIO's TextureSystem), ``mitsuba:`` (Mitsuba 3). Peers are
  optional (``pip install -e '.[peers]'``): `require_method` names the missing extra in one
  line, and studies call it before any work.

`describe` gives what the planner, the study and the report read about a method: the filter's
`FilterDescriptor`, or a `MethodInfo` with the same fields for the reference and the peers.
"""

from __future__ import annotations

from dataclasses import dataclass

from aliasing.errors import FilterError, suggest
from aliasing.filters import FilterOptions, descriptors, filter_names, get_descriptor
from aliasing.filters.options import SHARED_NAMES
from aliasing.peers import FAMILIES
from aliasing.peers.base import MethodInfo, PeerFamily

__all__ = ["Method", "parse_method", "check_method", "method_names", "describe", "require_method", "is_peer", "peer_names",
           "check_options", "parse_options", "honoured_options", "register_family", "families", "unknown_message"]

REFERENCE = "reference"
_FAMILIES: dict[str, PeerFamily] = dict(FAMILIES)


@dataclass(frozen=True)
class Method:
    """A parsed method name: ``kind`` "filter", "reference" or "peer"; for a peer its family and
    the family's parsed mode."""

    name: str
    kind: str
    family: PeerFamily | None = None
    mode: object = None


def register_family(family: PeerFamily, *, replace: bool = False) -> PeerFamily:
    """Add a peer family under its prefix (a renderer of one's own: see aliasing/peers/base.py)."""
    if not isinstance(family, PeerFamily):
        raise FilterError(f"register_family takes an aliasing.peers.base.PeerFamily, got {type(family).__name__}")
    if not family.prefix.isidentifier():
        raise FilterError(f"a peer family's prefix must be an identifier, got {family.prefix!r}")
    if family.prefix in _FAMILIES and not replace:
        raise FilterError(f"a peer family {family.prefix!r} is already registered; pass replace=True to replace it")
    _FAMILIES[family.prefix] = family
    return family


def families() -> dict[str, PeerFamily]:
    return dict(_FAMILIES)


def peer_names() -> list[str]:
    """The canonical name of every peer mode (a family may accept more spellings, e.g. gl:aniso3)."""
    return [f"{p}:{m}" for p, fam in _FAMILIES.items() for m in fam.modes]


def method_names(peers: bool = True) -> list[str]:
    """Every filter, the reference, and (``peers``) the peers' canonical names, in that order."""
    return filter_names() + [REFERENCE] + (peer_names() if peers else [])


def is_peer(name) -> bool:
    return isinstance(name, str) and ":" in name


def parse_method(name) -> Method:
    """The `Method` named ``name``; an unknown name is a FilterError listing the valid ones."""
    if isinstance(name, str) and ":" in name:
        prefix, mode = name.split(":", 1)
        fams = families()
        fam = fams.get(prefix)
        if fam is None:
            listed = ", ".join(f"{p}: (e.g. {p}:{f.modes[0]})" if f.modes else f"{p}:" for p, f in fams.items()) \
                or "none (no peer family is registered)"
            raise FilterError(f"unknown peer family {prefix!r} in method {name!r}{suggest(prefix, fams)}; valid prefixes: {listed}")
        parsed = fam.parse(mode)
        return Method(f"{prefix}:{parsed}", "peer", fam, parsed)
    if name == REFERENCE:
        return Method(name, "reference")
    if isinstance(name, str) and name in filter_names():
        return Method(name, "filter")
    from aliasing.filters.registry import broken_plugins

    broken = broken_plugins()
    if isinstance(name, str) and name in broken:  # an installed plug-in of that name failed to load: say so
        raise FilterError(broken[name])
    valid = method_names()
    raise FilterError(f"unknown method {name!r}{suggest(name, valid) if isinstance(name, str) else ''}; valid: {', '.join(valid)} "
                      f"(peers take modes after the prefix: {'; '.join(f.grammar for f in _FAMILIES.values())}; a plug-in "
                      f"filter: name its file with --plugin FILE or in the file's plugins = [...])")


def unknown_message(name) -> str:
    """"must be one of ..., got 'x' (did you mean ...?)" for a field naming a method."""
    valid = method_names()
    return (f"must be one of {', '.join(valid)} (or another mode of a peer: {'; '.join(f.grammar for f in _FAMILIES.values())}), "
            f"got {name!r}{suggest(name, valid) if isinstance(name, str) else ''}")


def check_method(name) -> str:
    """The canonical spelling of ``name`` (a filter, "reference" or a peer), else a FilterError."""
    return parse_method(name).name


def require_method(name) -> None:
    """Raise `MissingComponentError` (one line naming the extra) if ``name`` is a peer whose
    modules are not installed here; nothing for our own methods."""
    m = parse_method(name)
    if m.kind == "peer":
        from aliasing.components import require

        require(m.family.component)


def honoured_options(name) -> tuple:
    """The shared options (`aliasing.filters.options.SHARED_NAMES`) method ``name`` reads: a
    filter's descriptor ``honours``, a peer family's ``options``; the reference: none."""
    m = parse_method(name)
    if m.kind == "filter":
        return get_descriptor(m.name).honours
    if m.kind == "peer":
        return tuple(n for n in SHARED_NAMES if n in m.family.options)
    return ()


def check_options(name, options: FilterOptions, where: str = "options") -> None:
    """Refuse options a filter or peer would silently ignore: every shared option it does not
    honour (`honoured_options`) must keep its default, and it must declare every own option
    set (a peer declares none). The reference takes any (it is drawn for every scene)."""
    m = parse_method(name)
    if m.kind == "reference":
        return
    honoured = honoured_options(m.name)
    default = FilterOptions()
    bad = [n for n in SHARED_NAMES if n not in honoured and getattr(options, n) != getattr(default, n)]
    if bad:
        if m.kind == "peer":
            who, fix = f"the {m.family.prefix}: family", f"or spell the mode in the name ({m.family.grammar})"
        else:
            who = m.name
            able = [f for f, d in descriptors().items() if all(n in d.honours for n in bad)]
            fix = f"or use a filter that does ({', '.join(able)})" if able else "no filter honours them all"
        raise FilterError(f"{where}: {m.name} cannot honour the option(s) {', '.join(bad)} ({who} honours: "
                          f"{', '.join(honoured) or 'none'}); remove them, {fix}")
    if m.kind == "filter":
        options.for_filter(get_descriptor(m.name), where)
    elif options.params:
        raise FilterError(f"{where}: {m.name} has no option {', '.join(repr(k) for k, _ in options.params)} (a peer takes only "
                          f"the shared ones it honours: {', '.join(honoured) or 'none'}); remove it")


def parse_options(name, values, where: str = "options") -> FilterOptions:
    """The `FilterOptions` of a scene's or study's options table for method ``name``: its
    filter's own options declared and checked with the shared ones (`FilterOptions.from_mapping`,
    ``where.NAME`` in messages), then `check_options`."""
    m = parse_method(name)
    desc = get_descriptor(m.name) if m.kind == "filter" else None
    options = FilterOptions.from_mapping(values, where=where, descriptor=desc)
    check_options(m.name, options, where)
    return options


def describe(name):
    """The `FilterDescriptor` of a filter, or a `MethodInfo` for the reference and the peers."""
    m = parse_method(name)
    if m.kind == "filter":
        return get_descriptor(m.name)
    if m.kind == "reference":
        return MethodInfo(REFERENCE, summary="the exact area average of the texture over each pixel", module="aliasing.reference",
                          compile_group=REFERENCE)
    return m.family.describe(m.mode)
