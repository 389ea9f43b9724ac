"""The filter registry: every filter the toolkit knows, by name, as a `FilterDescriptor`.

Built-in filters register themselves from `aliasing.filters`; a filter from another package is
found through the entry-point group ``aliasing.filters`` (each entry point names a
`FilterDescriptor`, or a function returning one), loaded the first time a name is looked up; a
plug-in file or module (`aliasing.plugins`: ``--plugin``, a study's or scene's ``plugins``), a
script or a notebook registers one with `register_filter`. Everything else (render, plan, studies, check, the
report, the views) asks this registry, so a registered filter appears everywhere with no edit to
the project.
"""

from __future__ import annotations

from aliasing.errors import FilterError, suggest
from aliasing.filters.descriptor import FilterDescriptor

__all__ = ["register_filter", "unregister_filter", "get_descriptor", "filter_names", "descriptors", "broken_plugins", "origin",
           "entry_points", "ENTRY_POINT_GROUP"]

ENTRY_POINT_GROUP = "aliasing.filters"
_REGISTRY: dict[str, FilterDescriptor] = {}
_BUILTIN: set[str] = set()
_FROM_ENTRY_POINTS: dict = {}  # filter name -> its importlib.metadata.EntryPoint
_BROKEN: dict[str, str] = {}  # entry-point name -> why it failed to load
_entry_points_loaded = False


def register_filter(descriptor: FilterDescriptor, *, replace: bool = False, builtin: bool = False) -> FilterDescriptor:
    """Add ``descriptor`` under its name; a second filter of the same name is refused unless
    ``replace`` (a built-in filter is never replaced). Returns the descriptor."""
    if not isinstance(descriptor, FilterDescriptor):
        raise FilterError(f"register_filter takes a FilterDescriptor (aliasing.filters.FilterDescriptor), got {type(descriptor).__name__}")
    name = descriptor.name
    if name in _BUILTIN and not builtin:
        raise FilterError(f"{name!r} is a built-in filter and cannot be replaced; register yours under another name")
    if name in _REGISTRY and not replace and _REGISTRY[name] is not descriptor:
        raise FilterError(f"a filter named {name!r} is already registered (from {_REGISTRY[name].module}); pass replace=True to replace it")
    _REGISTRY[name] = descriptor
    if builtin:
        _BUILTIN.add(name)
    return descriptor


def unregister_filter(name: str) -> None:
    """Remove a filter a script or plug-in registered (built-in ones stay)."""
    if name in _BUILTIN:
        raise FilterError(f"{name!r} is a built-in filter and cannot be removed")
    _REGISTRY.pop(name, None)


def _load_entry_points() -> None:
    """Register the filters of the ``aliasing.filters`` entry points, once per process. One that
    fails to load is named once in a warning and remembered: commands that do not use it go on,
    and asking for its filter fails with its import error (`broken_plugins`)."""
    global _entry_points_loaded
    if _entry_points_loaded:
        return
    _entry_points_loaded = True
    import warnings
    from importlib.metadata import entry_points

    for ep in entry_points(group=ENTRY_POINT_GROUP):
        dist = getattr(ep, "dist", None)
        where = f"the filter plug-in {ep.name!r} ({ep.value}, entry point group {ENTRY_POINT_GROUP!r}" + (
            f", distribution {dist.name} {dist.version})" if dist is not None else ")")
        try:
            obj = ep.load()
            desc = obj() if callable(obj) and not isinstance(obj, FilterDescriptor) else obj
            if not isinstance(desc, FilterDescriptor):
                raise FilterError(f"it must name a FilterDescriptor (or a function returning one), got {type(desc).__name__}")
            if desc.name not in _REGISTRY:
                register_filter(desc)
                _FROM_ENTRY_POINTS[desc.name] = ep
        except Exception as e:  # a broken plug-in must not break the toolkit: name it once, fail only where it is used
            why = " ".join(f"{type(e).__name__}: {e}".split()) if not isinstance(e, FilterError) else " ".join(str(e).split())
            _BROKEN[ep.name] = f"{where} failed to load: {why}; fix or uninstall that distribution"
            warnings.warn(f"aliasing: {_BROKEN[ep.name]} (commands that do not use {ep.name!r} go on)", RuntimeWarning, stacklevel=2)


def broken_plugins() -> dict:
    """{entry-point name: one-line error} of the entry-point plug-ins that failed to load."""
    _load_entry_points()
    return dict(_BROKEN)


def origin(name: str) -> str:
    """Where the filter ``name`` came from: "builtin", "entry point" or "script" (a plug-in
    file or module, a script, a notebook: `register_filter` called at run time)."""
    _load_entry_points()
    if name in _BUILTIN:
        return "builtin"
    if name in _FROM_ENTRY_POINTS:
        return "entry point"
    return "script"


def entry_points() -> dict:
    """{filter name: its importlib.metadata.EntryPoint} of the filters entry points registered."""
    _load_entry_points()
    return dict(_FROM_ENTRY_POINTS)


def descriptors() -> dict[str, FilterDescriptor]:
    """Every registered filter, built-in ones first in their documented order."""
    _load_entry_points()
    return dict(_REGISTRY)


def filter_names() -> list[str]:
    return list(descriptors())


def get_descriptor(name: str) -> FilterDescriptor:
    """The descriptor registered as ``name``; an unknown name lists the valid ones."""
    reg = descriptors()
    if isinstance(name, str) and name in reg:
        return reg[name]
    if isinstance(name, str) and name in _BROKEN:
        raise FilterError(_BROKEN[name])
    if name == "reference":
        raise FilterError("'reference' is the ground truth, not a filter: it has no descriptor (aliasing.reference renders it)")
    raise FilterError(f"unknown filter {name!r}{suggest(name, reg) if isinstance(name, str) else ''}; valid filters: {', '.join(reg)}")
