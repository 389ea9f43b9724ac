"""What computed a number: the fingerprint of the source code and the library versions behind a
study cell.

A cell of a study is cached under a key (`aliasing.study.cells.cell_key`); for the cache to be
honest the key must change whenever the code that computed the cell changes. A *fingerprint* is
that part of the key:

- the method's own code: the module of a filter's descriptor and every module it imports inside
  the package (or inside a plug-in's own folder), found by reading their ``import`` statements
  (`aliasing.sources.source_closure`; a package's ``__init__`` counts only where a name is taken
  from it, so ``from aliasing.filters import get_filter`` makes every built-in filter part of the
  importer's code, as ``get_filter`` can call any of them); for a plug-in file, the text it was
  loaded from; for a filter defined in a script or a notebook cell, the source of its functions;
  for a peer, its family's module and the peer library's version;
- the frame path every cell shares (scene building, rasterizer, reference, metrics, the cell's
  own assembly): the closure of `COMMON_ROOTS`, with every method's own module left out, so that
  editing one filter recomputes that filter's cells and not the others';
- the versions of the libraries that move numbers (`aliasing.sources.LIBRARIES`) and of Python.
"""

from __future__ import annotations

import dataclasses
import hashlib
import inspect
import sys
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

from aliasing.sources import digest_files, library_versions, module_origin, names_imported_by, source_closure

__all__ = ["Fingerprint", "method_fingerprint", "COMMON_ROOTS"]

#: The modules whose closure is the frame path every cell shares: the cell's assembly (scenes,
#: rasterization, rendering), the ground truth and the metrics.
COMMON_ROOTS = ("aliasing.study.cells", "aliasing.reference", "aliasing.metrics", "aliasing.render")


@dataclass(frozen=True)
class Fingerprint:
    """The fingerprint of one method's cells: ``digest`` (hex, 16 characters) over ``method``
    (the method's own code), ``common`` (the shared frame path) and ``libraries``; ``files`` maps
    every source file it covers (relative to its root) to its SHA-256."""

    method: str
    digest: str
    method_digest: str
    common_digest: str
    libraries: dict
    files: dict

    def record(self) -> dict:
        """What a study.json keeps of it."""
        return {"digest": self.digest, "method": self.method_digest, "common": self.common_digest, "files": dict(sorted(self.files.items()))}


def _method_modules() -> set:
    """The modules of every registered method (filters and peer families): each is its own
    method's code, never the shared frame path."""
    from aliasing.filters.registry import descriptors
    from aliasing.methods import families

    mods = {d.module for d in descriptors().values() if d.module}
    mods |= {getattr(f.draw, "__module__", "") for f in families().values()}
    return {m for m in mods if m}


def _stable(v, depth: int = 0) -> str:
    """A text for a value that is the same in every process (sets sorted: their order follows the
    string hash seed), for what a script's filter reads: numbers, strings, containers, arrays."""
    import numpy as np

    if depth > 6:
        return "..."
    if v is None or isinstance(v, (bool, int, float, complex, str, bytes)):
        return repr(v)
    if isinstance(v, (set, frozenset)):
        return "{" + ", ".join(sorted(_stable(x, depth + 1) for x in v)) + "}"
    if isinstance(v, (list, tuple)):
        return type(v).__name__ + "(" + ", ".join(_stable(x, depth + 1) for x in v) + ")"
    if isinstance(v, dict):
        return "{" + ", ".join(sorted(f"{_stable(k, depth + 1)}: {_stable(x, depth + 1)}" for k, x in v.items())) + "}"
    if isinstance(v, np.ndarray):
        return f"ndarray({v.dtype}, {v.shape}, {hashlib.sha256(np.ascontiguousarray(v).tobytes()).hexdigest()})"
    if isinstance(v, np.generic):
        return repr(v.item())
    if dataclasses.is_dataclass(v) and not isinstance(v, type):  # an Option of the descriptor: its fields
        return type(v).__name__ + _stable({f.name: getattr(v, f.name) for f in dataclasses.fields(v)}, depth + 1)
    if isinstance(v, type):
        return f"<class {v.__module__}.{v.__qualname__}>"
    return f"<{type(v).__module__}.{type(v).__qualname__}>"


def _code_digest(fn, seen=None) -> str:
    """The code of a function defined in a script or a notebook cell and of everything it reads
    from its module: the functions and classes it calls there (recursively), the module-level
    values it reads, its defaults and closure (a helper or a constant edited in the script is
    then a changed fingerprint). Imported modules are named, not followed: their versions are the
    libraries'; a package module they reach is in the shared frame path."""
    import types

    seen = set() if seen is None else seen
    fn = getattr(fn, "py_func", fn)  # a numba dispatcher: its Python function
    if id(fn) in seen:
        return "<recursive>"
    seen.add(id(fn))
    if isinstance(fn, type):  # a class of the script: its source, else its methods
        try:
            return hashlib.sha256(inspect.getsource(fn).encode()).hexdigest()
        except (OSError, TypeError):
            return hashlib.sha256("\n".join(_code_digest(v, seen) for k, v in sorted(vars(fn).items())
                                            if inspect.isfunction(v)).encode()).hexdigest()
    code = getattr(fn, "__code__", None)
    if code is None:
        return _stable(fn)
    h = hashlib.sha256()
    try:
        h.update(inspect.getsource(fn).encode())
    except (OSError, TypeError):  # no source (python -): the code objects
        def walk(c):
            h.update(c.co_code)
            for k in c.co_consts:
                walk(k) if inspect.iscode(k) else h.update(_stable(k).encode())
        walk(code)
    names = set()

    def collect(c):
        names.update(c.co_names)
        for k in c.co_consts:
            if inspect.iscode(k):
                collect(k)

    collect(code)
    env = getattr(fn, "__globals__", {})
    module = env.get("__name__")
    for name in sorted(names):
        if name not in env:
            continue
        v = env[name]
        if isinstance(v, types.ModuleType):
            h.update(f"{name}=module {v.__name__}".encode())
        elif (inspect.isfunction(v) or isinstance(v, type) or hasattr(v, "py_func")) and getattr(v, "__module__", None) == module:
            h.update(f"{name}={_code_digest(v, seen)}".encode())  # the script's own helper: followed
        elif callable(v) and not isinstance(v, (list, tuple, dict)):
            h.update(f"{name}=<{getattr(v, '__module__', '')}.{getattr(v, '__qualname__', type(v).__name__)}>".encode())
        else:
            h.update(f"{name}={_stable(v)}".encode())
    h.update(_stable(fn.__defaults__).encode() + _stable(fn.__kwdefaults__).encode())
    for cell in fn.__closure__ or ():
        try:
            v = cell.cell_contents
        except ValueError:
            continue
        h.update((_code_digest(v, seen) if inspect.isfunction(v) else _stable(v)).encode())
    return h.hexdigest()


def _plugin_dirs() -> list:
    from aliasing.plugins import loaded_plugins

    return [Path(p.root) for p in loaded_plugins() if p.root]


def _closure(roots, **kw) -> tuple[str, dict, dict]:
    """(digest, {file: sha256}, {module: path}) of `aliasing.sources.source_closure` of ``roots``."""
    paths = source_closure(roots, **kw)
    digest, files = digest_files(paths)
    return digest, files, paths


def _method_files(name: str) -> tuple[str, dict, dict]:
    """(digest, files, module paths) of a method's own code."""
    from aliasing.methods import parse_method

    m = parse_method(name)
    if m.kind == "reference":  # the ground truth is the shared frame path itself
        return hashlib.sha256(b"reference").hexdigest(), {}, {}
    if m.kind == "peer":
        module = getattr(m.family.draw, "__module__", "")
        digest, files, paths = _closure([module])
        from aliasing.components import COMPONENTS

        versions = {}
        for mod in COMPONENTS.get(m.family.component, ("", ()))[1]:
            try:
                versions[mod] = metadata.version(mod)
            except metadata.PackageNotFoundError:
                versions[mod] = "absent"
        if m.family.versions is not None:  # the renderer itself (a GL driver), where its modules do not say it
            versions.update({str(k): str(v) for k, v in m.family.versions().items()})
        extra = ";".join(f"{k}={v}" for k, v in sorted(versions.items()))
        return (hashlib.sha256(f"{digest} {extra}".encode()).hexdigest(), {**files, **{f"<{k}>": v for k, v in versions.items()}},
                paths)
    from aliasing.filters import get_descriptor
    from aliasing.filters.registry import entry_points
    from aliasing.plugins import loaded_plugins

    d = get_descriptor(m.name)
    module_ok = d.module not in ("", "__main__", "__mp_main__") and module_origin(d.module)[0] is not None
    own_root = _module_root(d.module) if module_ok else []
    files_loaded = [p for p in loaded_plugins() if p.kind == "file"]
    file_modules = {p.module for p in files_loaded}
    # a plug-in file: the one the filter's functions come from, else (functions from a module of
    # its own, e.g. a kernels module beside it) the one that registered the filter
    owners = [p for p in files_loaded if p.module == d.module] or (
        [p for p in reversed(files_loaded) if m.name in p.filters][:1] if d.module not in file_modules else [])
    for p in owners:  # the text it was run from, what it imports, and the filter's module
            p.check_current()  # edited since: this process would not run the file as it is
            roots = sorted(names_imported_by(p.text, p.module)) + ([d.module] if module_ok and d.module not in file_modules else [])
            digest, files, paths = _closure(roots, within=[p.root, *own_root])
            own = {f"<plug-in file {p.file}>": p.sha256}
            return hashlib.sha256(f"{p.sha256} {digest}".encode()).hexdigest(), {**files, **own}, paths
    if not module_ok:  # defined in a script or a notebook: its functions, what they read there, its declared fields
        parts = [_code_digest(getattr(d, k)) for k in ("sample", "shade", "view") if getattr(d, k) is not None]
        parts.append(_stable({k: v for k, v in vars(d).items() if not callable(v)}))
        digest = hashlib.sha256("\n".join(parts).encode()).hexdigest()
        return digest, {f"<{d.module or 'script'}:{m.name}>": digest}, {}
    # the filter's module and what it imports, in the package, its own package (an installed or a
    # script's module) and the plug-ins' folders; another method's module it imports is its code too
    digest, files, paths = _closure([d.module], within=own_root)
    ep = entry_points().get(m.name)
    dist = getattr(ep, "dist", None)
    if dist is not None:  # an entry point: its distribution's version too
        files[f"<distribution {dist.name}>"] = dist.version
        digest = hashlib.sha256(f"{digest} {dist.name}={dist.version}".encode()).hexdigest()
    return digest, files, paths


def _module_root(module: str) -> list:
    """The folder of ``module``'s top-level package (a module outside this package: its own code
    is what that package holds), or nothing for a single-file module (only the file counts)."""
    path, is_package = module_origin(module.split(".")[0])
    return [path.parent] if path is not None and is_package else []


#: Which version of each imported source file this process first fingerprinted, where no compiled
#: file records it (`_check_unchanged_since_import`).
_SEEN_AT_IMPORT: dict = {}
#: method -> (fingerprint, ((path, size, mtime), ...)): made again only when a file changed.
_MEMO: dict = {}


def _check_unchanged_since_import(paths: dict) -> None:
    """Refuse a module whose file changed after this process imported it: a key would name the
    new code while the process runs the old. A time-stamp ``.pyc`` records the size and time of
    the source it was compiled from; without one, the first digest this process saw stands in."""
    from aliasing.errors import AliasingError
    from aliasing.sources import file_sha256

    from aliasing.plugins import loaded_plugins

    plugin_modules = {p.module for p in loaded_plugins() if p.kind == "file"}  # (their text is checked by Plugin.check_current)
    for name, path in paths.items():
        mod = sys.modules.get(name)
        if mod is None or name in plugin_modules:
            continue
        st = path.stat()
        stale = None
        cached = getattr(mod, "__cached__", None)
        try:
            with open(cached, "rb") as f:
                head = f.read(16)
            if len(head) == 16 and int.from_bytes(head[4:8], "little") == 0:  # (mtime, size) of the source compiled
                stale = (int.from_bytes(head[8:12], "little"), int.from_bytes(head[12:16], "little")) != (
                    int(st.st_mtime) & 0xFFFFFFFF, st.st_size & 0xFFFFFFFF)
        except (OSError, TypeError):
            pass
        if stale is None:
            first = _SEEN_AT_IMPORT.setdefault(str(path), file_sha256(path))
            stale = first != file_sha256(path)
        if stale:
            raise AliasingError(f"{path} changed since this process imported {name}: numbers made now would come from the old "
                                f"code; restart Python (in a notebook, restart its kernel) to use the edit")


def _stats(paths) -> tuple:
    out = []
    for p in paths:
        try:
            st = p.stat()
            out.append((str(p), st.st_size, st.st_mtime_ns))
        except OSError:
            out.append((str(p), -1, -1))
    return tuple(out)


def method_fingerprint(name: str) -> Fingerprint:
    """The `Fingerprint` of the cells of method ``name`` (a filter, "reference" or a peer), made
    from the files as they are now (kept per process while none of them changes); refused where
    a file changed after this process imported it."""
    memo = _MEMO.get(name)
    if memo is not None and memo[2] == _plugin_key() and _stats(Path(p) for p, _, _ in memo[1]) == memo[1]:
        return memo[0]
    method_digest, files, paths = _method_files(name)
    common_digest, common, common_paths = _closure(COMMON_ROOTS, exclude=_method_modules())
    _check_unchanged_since_import({**common_paths, **paths})
    libs = library_versions()
    blob = f"{method_digest}\n{common_digest}\n" + "\n".join(f"{k}={v}" for k, v in sorted(libs.items()))
    fp = Fingerprint(name, hashlib.sha256(blob.encode()).hexdigest()[:16], method_digest[:16], common_digest[:16], libs,
                     {**common, **files})
    if not any(k.startswith("<") for k in files):  # only file-backed code is kept (a script's filter is digested anew)
        _MEMO[name] = (fp, _stats({**common_paths, **paths}.values()), _plugin_key())
    return fp


def _plugin_key() -> tuple:
    """Which plug-in files (and versions of them) this process has loaded."""
    from aliasing.plugins import loaded_plugins

    return tuple((p.file, p.sha256, _stats([Path(p.file)]) if p.file else ()) for p in loaded_plugins())  # an edit on disk: made again
