"""The filter registry: every filter the toolkit knows, by name, as a `FilterDescriptor`.

Built-in filters register themselves from `aliasing.filters`; a filter from another package is
found through the entry-point group ``aliasing.filters`` (each entry point names a
`FilterDescriptor`, or a function returning one), loaded the first time a name is looked up; a
script registers one with `register_filter`. Everything else (render, plan, studies, check, the
report, the views) asks this registry, so a registered filter appears everywhere with no edit to
the project.
"""

from __future__ import annotations

from aliasing.errors import FilterError, suggest
from aliasing.filters.descriptor import FilterDescriptor

__all__ = ["register_filter", "unregister_filter", "get_descriptor", "filter_names", "descriptors", "plugin_modules", "ENTRY_POINT_GROUP"]

ENTRY_POINT_GROUP = "aliasing.filters"
_REGISTRY: dict[str, FilterDescriptor] = {}
_BUILTIN: set[str] = set()
_FROM_ENTRY_POINTS: set[str] = set()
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
    global _entry_points_loaded
    if _entry_points_loaded:
        return
    _entry_points_loaded = True
    from importlib.metadata import entry_points

    for ep in entry_points(group=ENTRY_POINT_GROUP):
        try:
            obj = ep.load()
            desc = obj() if callable(obj) and not isinstance(obj, FilterDescriptor) else obj
        except Exception as e:  # a broken plug-in must not break the toolkit: name it
            raise FilterError(f"the filter plug-in {ep.name!r} ({ep.value}, entry point group {ENTRY_POINT_GROUP!r}) failed to load: "
                              f"{type(e).__name__}: {e}") from None
        if not isinstance(desc, FilterDescriptor):
            raise FilterError(f"the filter plug-in {ep.name!r} ({ep.value}) must name a FilterDescriptor, got {type(desc).__name__}")
        if desc.name not in _REGISTRY:
            register_filter(desc)
            _FROM_ENTRY_POINTS.add(desc.name)


def plugin_modules() -> tuple:
    """The modules that define the filters scripts registered with `register_filter` (not the
    built-in ones, not those from entry points, which every process finds by itself): a study's
    worker processes import them, which registers the filters there too. A filter defined in a
    script's ``__main__`` is registered again when the worker re-runs the script's top level."""
    mods = []
    for name, d in _REGISTRY.items():
        if name in _BUILTIN or name in _FROM_ENTRY_POINTS or d.module in ("", "__main__", "__mp_main__"):
            continue
        mods.append(d.module)
    return tuple(dict.fromkeys(mods))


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
    if name == "reference":
        raise FilterError("'reference' is the ground truth, not a filter: it has no descriptor (aliasing.reference renders it)")
    raise FilterError(f"unknown filter {name!r}{suggest(name, reg) if isinstance(name, str) else ''}; valid filters: {', '.join(reg)}")
