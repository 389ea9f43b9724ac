"""Plug-ins: a user's filters (or peer families) from a file or a module, with no packaging.

Ways in, all ending in `aliasing.filters.register_filter`:

- a Python file or an importable module named by ``--plugin FILE_OR_MODULE`` (every command) or by
  ``plugins = ["my_filters.py", "pkg.module"]`` in a study or scene file (paths relative to that
  file): importing it runs its ``register_filter`` calls (`load_plugin`);
- the entry-point group ``aliasing.filters`` of an installed distribution
  (`aliasing.filters.registry`);
- ``register_filter`` called from a script or a notebook cell.

A study's worker processes, local or on a Dask cluster, get the same filters from
`worker_payload`: the text of each plug-in file (run there under the same module name, so the
workers run exactly the code the study fingerprinted, `aliasing.fingerprint`), module plug-ins by
name, and filters registered from a script or a notebook cell by value (cloudpickle). No worker
re-runs the calling script, so a script needs no ``if __name__ == "__main__"`` guard.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import re
import sys
from dataclasses import asdict, dataclass, field
from importlib import metadata
from pathlib import Path

from aliasing.errors import PluginError

_PACKAGE_DIR = Path(__file__).resolve().parent

__all__ = ["Plugin", "load_plugin", "load_plugins", "loaded_plugins", "plugin_records", "worker_payload", "install_payload"]


@dataclass(frozen=True)
class Plugin:
    """One loaded plug-in: how it was named (``spec``), its ``kind`` ("file", "module", "entry
    point" or "script"), the module it was loaded as, its file and that file's SHA-256, its
    distribution and version where it has one, the filters it registered, and ``root``: the
    folder whose modules it imports count as its code (`aliasing.fingerprint`)."""

    spec: str
    kind: str
    module: str
    file: str = ""
    sha256: str = ""
    distribution: str = ""
    version: str = ""
    filters: tuple = ()
    root: str = ""
    #: the text of a plug-in file as it was run (what workers run, and what its SHA-256 is of)
    text: str = field(default="", repr=False)

    def record(self) -> dict:
        """What a study.json and the report's environment section list."""
        d = asdict(self)
        d.pop("text")
        d["filters"] = list(self.filters)
        return d

    def check_current(self) -> None:
        """Refuse a plug-in file edited since it was loaded: this process runs the old text, so
        numbers made now would not come from the file as it is (load it again to use the edit)."""
        if self.kind == "file" and Path(self.file).is_file():
            from aliasing.sources import file_sha256

            if file_sha256(self.file) != self.sha256:
                raise PluginError(f"plug-in file {self.file!r} changed since it was loaded; load it again "
                                  f"(aliasing.plugins.load_plugin, or run the command again) to use the edit")


_LOADED: dict[str, Plugin] = {}
_INSTALLED_PAYLOAD: set = set()


def _is_path(spec: str) -> bool:
    return spec.endswith(".py") or "/" in spec or "\\" in spec


def _registered() -> dict:
    """{name: descriptor} now (`_new_since` compares by identity: a file loaded again registers
    the same names anew)."""
    from aliasing.filters.registry import descriptors

    return descriptors()


def _new_since(before: dict) -> set:
    return {n for n, d in _registered().items() if before.get(n) is not d}


def _families() -> dict:
    from aliasing.methods import families

    return families()


def _families_added(before: dict) -> bool:
    """Whether a peer family was registered (or replaced) since ``before`` (a plug-in may bring one)."""
    now = _families()
    return any(before.get(k) is not v for k, v in now.items())


def _one_line(e: BaseException, files=()) -> str:
    """The error in one line, with the line of the plug-in's own code where it happened: the
    deepest frame in one of ``files`` (a SyntaxError's own position), else the deepest frame
    outside this package."""
    where = ""
    if isinstance(e, SyntaxError) and e.filename:
        where = f" (line {e.lineno} of {Path(e.filename).name})"
    else:
        own = {str(Path(f).resolve()) for f in files}
        tb, outside = e.__traceback__, ""
        while tb is not None:
            name = tb.tb_frame.f_code.co_filename
            try:
                resolved = str(Path(name).resolve())
            except (OSError, ValueError):
                resolved = name
            if resolved in own:
                where = f" (line {tb.tb_lineno} of {Path(name).name})"
            elif not resolved.startswith(str(_PACKAGE_DIR)) and not name.startswith("<frozen"):
                outside = f" (line {tb.tb_lineno} of {Path(name).name})"
            tb = tb.tb_next
        where = where or outside
    text = e.msg if isinstance(e, SyntaxError) and e.msg else str(e)
    return f"{type(e).__name__}: {' '.join(text.split())}{where}"


def _registered_nothing(where: str, what: str, text: str) -> PluginError:
    hint = (" (it defines a FilterDescriptor: end it with `register_filter(DESCRIPTOR)`, from aliasing.filters)"
            if "FilterDescriptor(" in text else "; a plug-in registers its filters when imported, with aliasing.filters.register_filter")
    return PluginError(f"{where}: {what} registered no filter{hint}")


def _module_name(path: Path) -> str:
    stem = re.sub(r"\W", "_", path.stem) or "plugin"
    return f"aliasing_plugin_{stem}_{hashlib.sha1(str(path).encode()).hexdigest()[:8]}"


def _exec_file(module_name: str, path: Path, text: str):
    """Run a plug-in file's text as module ``module_name`` (in sys.modules before it runs, so that
    its functions pickle by reference in processes that load it the same way)."""
    from aliasing.filters.registry import unregister_filter

    old = _LOADED.get(str(path))
    if old is not None:  # the file changed since it was loaded: its filters are registered again
        for name in old.filters:
            unregister_filter(name)
    spec = importlib.util.spec_from_loader(module_name, loader=None, origin=str(path))
    module = importlib.util.module_from_spec(spec)
    module.__file__ = str(path)
    if str(path.parent) not in sys.path:  # its own helper modules beside it import as they would from a script
        sys.path.append(str(path.parent))
    from aliasing.sources import add_code_root

    add_code_root(path.parent)  # its folder's modules are its code (fingerprints, numba's cache keys)
    sys.modules[module_name] = module
    try:
        exec(compile(text, str(path), "exec"), module.__dict__)
    except BaseException:
        sys.modules.pop(module_name, None)
        raise
    return module


def load_plugin(spec: str, *, base=None, where: str = "--plugin") -> Plugin:
    """Load the plug-in ``spec`` (a ``.py`` file, relative to ``base``, or a module name) once per
    process and return what it is; a missing file, an unknown module or an import that fails is
    a `PluginError` in one line naming ``where``."""
    if not isinstance(spec, str) or not spec.strip():
        raise PluginError(f"{where}: a plug-in is a .py file or a module name (e.g. \"my_filters.py\" or \"pkg.filters\"), got {spec!r}")
    before = _registered()
    families_before = _families()
    if _is_path(spec) or Path(spec).is_dir():
        path = Path(spec).expanduser()
        if not path.is_absolute():
            path = Path(base or ".") / path
        path = path.resolve()
        if path.is_dir():
            raise PluginError(f"{where}: {spec!r} is a folder; give a .py file in it (a plug-in is a .py file or a module name)")
        if not path.is_file():
            rel = f" (relative paths are taken from {str(Path(base or '.').resolve())!r})" if not Path(spec).is_absolute() else ""
            raise PluginError(f"{where}: plug-in file {spec!r} does not exist{rel}; give the path of a .py file that calls register_filter")
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as e:
            raise PluginError(f"{where}: cannot read plug-in file {str(path)!r} ({e}); check the file") from None
        sha = hashlib.sha256(text.encode()).hexdigest()
        old = _LOADED.get(str(path))
        if old is not None and old.sha256 == sha:
            return old
        name = _module_name(path)
        try:
            _exec_file(name, path, text)
        except Exception as e:
            raise PluginError(f"{where}: plug-in file {str(path)!r} failed to import: {_one_line(e, [path])}") from None
        if not _new_since(before) and not _families_added(families_before):
            sys.modules.pop(name, None)
            raise _registered_nothing(where, f"plug-in file {str(path)!r}", text)
        plugin = Plugin(spec, "file", name, str(path), sha, filters=tuple(sorted(_new_since(before))), root=str(path.parent),
                        text=text)
        _LOADED[str(path)] = plugin
        return plugin
    if spec in _LOADED:
        return _LOADED[spec]
    try:
        module = importlib.import_module(spec)
    except ModuleNotFoundError as e:
        if e.name and spec.startswith(e.name):
            raise PluginError(f"{where}: no module named {spec!r} (a plug-in is a .py file or an importable module); "
                              f"check the name, or give the file's path") from None
        raise PluginError(f"{where}: plug-in module {spec!r} failed to import: {_one_line(e)}") from None
    except Exception as e:
        raise PluginError(f"{where}: plug-in module {spec!r} failed to import: {_one_line(e)}") from None
    file = getattr(module, "__file__", "") or ""
    from aliasing.filters.registry import descriptors

    already = [n for n, d in descriptors().items() if d.module == spec or d.module.startswith(spec + ".")]  # imported before
    if not _new_since(before) and not already and not _families_added(families_before):
        text = Path(file).read_text(encoding="utf-8", errors="replace") if file and Path(file).is_file() else ""
        raise _registered_nothing(where, f"plug-in module {spec!r}", text)
    dist, version = _distribution(spec)
    root = ""
    if file:
        top = importlib.import_module(spec.split(".")[0])
        root = str(Path(top.__file__).resolve().parent) if getattr(top, "__path__", None) else str(Path(file).resolve().parent)
    plugin = Plugin(spec, "module", spec, file, _sha(file), dist, version, tuple(sorted(_new_since(before) | set(already))), root)
    _LOADED[spec] = plugin
    return plugin


def load_plugins(specs, *, base=None, where: str = "plugins") -> tuple:
    """`load_plugin` of each of ``specs`` (a list of strings), in order; ``where`` names the field."""
    if isinstance(specs, str):
        raise PluginError(f"{where} must be a list of plug-in files or modules, got the string {specs!r}; write [{specs!r}]")
    if not isinstance(specs, (list, tuple)):
        raise PluginError(f"{where} must be a list of plug-in files or modules (e.g. [\"my_filters.py\"]), got {specs!r}")
    return tuple(load_plugin(s, base=base, where=f"{where}[{k}]") for k, s in enumerate(specs))


def _sha(file: str) -> str:
    if not file or not Path(file).is_file():
        return ""
    from aliasing.sources import file_sha256

    return file_sha256(file)


def _distribution(module: str) -> tuple[str, str]:
    """(distribution, version) that provides ``module``'s top-level package, ("", "") if none."""
    try:
        names = metadata.packages_distributions().get(module.split(".")[0], [])
    except Exception:  # a broken metadata folder on sys.path: no distribution to name
        return "", ""
    for dist in names:
        try:
            return dist, metadata.version(dist)
        except metadata.PackageNotFoundError:
            continue
    return "", ""


def loaded_plugins() -> list:
    """The plug-ins this process loaded by file or module name, in load order."""
    return list(_LOADED.values())


def _script_filters() -> dict:
    """{name: descriptor} of the filters registered by something that is neither built in, an
    entry point, nor a loaded plug-in: a script, a notebook cell, or a module it imported."""
    from aliasing.filters.registry import descriptors, origin

    covered = {n for p in _LOADED.values() for n in p.filters}
    return {n: d for n, d in descriptors().items() if origin(n) == "script" and n not in covered}


def plugin_records() -> list:
    """Every plug-in filter known here, as `Plugin.record` dicts: the loaded files and modules,
    the entry points (with their distribution) and the filters registered from scripts."""
    out = [p.record() for p in _LOADED.values()]
    out += [p.record() for p in _entry_point_plugins()]
    for name, d in _script_filters().items():
        from aliasing.sources import module_origin as _origin

        path, _ = _origin(d.module) if d.module not in ("", "__main__", "__mp_main__") else (None, False)
        out.append(Plugin(d.module or "__main__", "script", d.module or "__main__", str(path or ""), _sha(str(path or "")),
                          *_distribution(d.module) if path else ("", ""), (name,)).record())
    return out


def _entry_point_plugins() -> list:
    """The entry-point plug-ins that registered a filter, as `Plugin` records."""
    from aliasing.filters.registry import descriptors, entry_points

    reg = descriptors()
    out = []
    for name, ep in entry_points().items():
        module = reg[name].module if name in reg else ep.value.split(":")[0]
        file = getattr(sys.modules.get(module), "__file__", "") or ""
        dist = getattr(ep, "dist", None)
        out.append(Plugin(ep.value, "entry point", module, file, _sha(file), dist.name if dist else "", dist.version if dist else "",
                          (name,), str(Path(file).resolve().parent) if file else ""))
    return out


def _script_families() -> list:
    """The peer families registered at run time (not the built-in ones)."""
    from aliasing.methods import families
    from aliasing.peers import FAMILIES

    return [f for p, f in families().items() if FAMILIES.get(p) is not f]


def worker_payload() -> bytes:
    """What a study's worker processes need to register this process's plug-in filters: the
    plug-in files' text, the plug-in modules' names, and the filters and peer families registered
    from a script, a notebook or a module it imported (by value: cloudpickle sends a function of
    an importable module by reference, one of a script or a cell by value); one that cannot be
    sent is refused in one line."""
    import cloudpickle

    files, modules, by_value = [], [], []
    for p in _LOADED.values():
        if p.kind == "file":
            files.append((p.module, p.file, p.text))
        else:
            modules.append(p.spec)
    for name, d in list(_script_filters().items()) + [(f"{f.prefix}:", f) for f in _script_families()]:
        try:
            cloudpickle.dumps(d)
        except Exception as e:
            raise PluginError(f"{'filter' if not name.endswith(':') else 'peer family'} {name!r} was registered from "
                              f"{getattr(d, 'module', '') or 'a script'} and cannot be sent to the study's worker processes "
                              f"({type(e).__name__}: {' '.join(str(e).split())}); put it in a .py file named in the study's "
                              f"plugins (or --plugin), or run the study with workers=1") from None
        by_value.append(d)
    return cloudpickle.dumps({"files": files, "modules": list(dict.fromkeys(modules)), "descriptors": by_value})


def install_payload(payload: bytes) -> None:
    """Register, in this worker process, the plug-in filters of `worker_payload` (once per
    payload); a plug-in file whose text changed since an earlier payload is run again."""
    key = hashlib.sha256(payload).hexdigest()
    if key in _INSTALLED_PAYLOAD:
        return
    import pickle

    from aliasing.filters.descriptor import FilterDescriptor
    from aliasing.filters.registry import descriptors, register_filter
    from aliasing.methods import register_family

    data = pickle.loads(payload)
    for module_name, file, text in data["files"]:
        sha = hashlib.sha256(text.encode()).hexdigest()
        old = _LOADED.get(file)
        if module_name not in sys.modules or old is None or old.sha256 != sha:
            before = set(descriptors())
            _exec_file(module_name, Path(file), text)
            filters = tuple(sorted(set(descriptors()) - before)) or (old.filters if old else ())
            _LOADED[file] = Plugin(file, "file", module_name, file, sha, filters=filters, root=str(Path(file).parent), text=text)
    for module in data["modules"]:
        importlib.import_module(module)
    have = descriptors()
    for d in data["descriptors"]:
        if isinstance(d, FilterDescriptor):
            if have.get(d.name) is not d:
                register_filter(d, replace=True)
        else:
            register_family(d, replace=True)
    _INSTALLED_PAYLOAD.add(key)
