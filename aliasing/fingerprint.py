"""What computed a number: a digest of the source code and the library versions behind a study cell.

A cell of a study is cached under a key (`aliasing.study.cells.cell_key`); for the cache to be
honest the key must change whenever the code that computed the cell changes. A *fingerprint* is
that part of the key:

- the method's own code: the module of a filter's descriptor and every module it imports inside
  the package (or inside a plug-in's own folder or package), found by reading their ``import``
  statements (`source_closure`); for a filter defined in a script or a notebook cell, the source
  of its functions; for a peer, its family's module and the peer library's version;
- the frame path every cell shares (scene building, rasterizer, reference, metrics, the cell's own
  assembly): the closure of `COMMON_ROOTS`, with every method's own module left out, so that
  editing one filter recomputes that filter's cells and not the others';
- the versions of the libraries that move numbers (`LIBRARIES`) and of Python.

Files are digested by content (SHA-256), never by time stamp, so a fresh clone of the same commit
reuses its cache and an edit to one line of a filter does not.
"""

from __future__ import annotations

import ast
import hashlib
import importlib.util
import inspect
import platform
import sys
from dataclasses import dataclass
from functools import lru_cache
from importlib import metadata
from pathlib import Path

__all__ = ["Fingerprint", "method_fingerprint", "library_versions", "source_closure", "file_sha256", "LIBRARIES", "COMMON_ROOTS"]

#: The distributions whose version can move a cell's numbers: the array and compiler stack, image
#: I/O and the texture peer, SSIM, FLIP and the colour transforms.
LIBRARIES = ("numpy", "numba", "llvmlite", "OpenImageIO", "scikit-image", "flip-evaluator", "colour-science")
#: The modules whose closure is the frame path every cell shares: the cell's assembly (scenes,
#: rasterization, rendering), the ground truth and the metrics.
COMMON_ROOTS = ("aliasing.study.cells", "aliasing.reference", "aliasing.metrics", "aliasing.render")

#: The modules that make keys and load plug-ins: they compute no number, so no closure follows them
#: (the kernel cache's locator imports this module, and a plug-in's loader reaches the registry).
KEY_MODULES = ("aliasing.fingerprint", "aliasing.plugins")

_PACKAGE_DIR = Path(__file__).resolve().parent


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


def file_sha256(path) -> str:
    """SHA-256 of a file's bytes (cached per path, size and modification time)."""
    p = Path(path)
    st = p.stat()
    return _file_sha256(str(p), st.st_size, st.st_mtime_ns)


@lru_cache(maxsize=4096)
def _file_sha256(path: str, size: int, mtime_ns: int) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def library_versions() -> dict:
    """{distribution: version} of `LIBRARIES` and Python ("absent" for one not installed)."""
    out = {"python": platform.python_version()}
    for dist in LIBRARIES:
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "absent"
    return out


def _origin(name: str):
    """(file, is_package) of an importable module name, or (None, False); never raises."""
    mod = sys.modules.get(name)
    if mod is not None and getattr(mod, "__file__", None):
        return Path(mod.__file__).resolve(), hasattr(mod, "__path__")
    try:
        spec = importlib.util.find_spec(name)
    except (ImportError, ValueError, AttributeError):
        return None, False
    if spec is None or not spec.origin or not spec.has_location:
        return None, False
    return Path(spec.origin).resolve(), spec.submodule_search_locations is not None


def _imported_names(path: Path, module: str, is_package: bool, top_level: bool = False) -> set:
    """The absolute module names a source file imports (at any depth: lazy imports in functions
    count); ``from X import Y`` gives X.Y and "X:Y" (X itself counts only if Y is not a submodule:
    a package's ``__init__`` is code of the importer only where a name is taken from it)."""
    st = path.stat()
    return _imported_names_of(str(path), st.st_size, st.st_mtime_ns, module, is_package, top_level)


def _module_level(tree):
    """The import statements run when a module is imported (not those inside functions)."""
    todo = list(tree.body)
    while todo:
        node = todo.pop()
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        elif isinstance(node, (ast.If, ast.Try, ast.With)):
            for key in ("body", "orelse", "finalbody", "handlers"):
                todo.extend(getattr(node, key, []))
        elif isinstance(node, ast.ExceptHandler):
            todo.extend(node.body)


@lru_cache(maxsize=4096)
def _imported_names_of(file: str, size: int, mtime_ns: int, module: str, is_package: bool, top_level: bool) -> frozenset:
    try:
        source = Path(file).read_bytes()
    except OSError:
        return frozenset()
    return names_imported_by(source, module, is_package, top_level)


def names_imported_by(source, module: str, is_package: bool = False, top_level: bool = False) -> frozenset:
    """`_imported_names` of a module's source text (bytes or str)."""
    try:
        tree = ast.parse(source)
    except (SyntaxError, ValueError):
        return frozenset()
    package = module if is_package else module.rpartition(".")[0]
    names = set()
    for node in (_module_level(tree) if top_level else ast.walk(tree)):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".") if package else []
                if node.level - 1 > len(parts):
                    continue
                parts = parts[: len(parts) - (node.level - 1)]
                base = ".".join(parts + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            if not base:
                continue
            for a in node.names:  # X.Y where Y is a submodule, else X itself (`source_closure` tells which exist)
                names.add(f"{base}.{a.name}" if a.name != "*" else base)
                names.add(f"{base}:{a.name}")
    return frozenset(names)


def source_closure(roots, *, within=(), exclude=(), top_level: bool = False) -> dict:
    """{module name: file} of the modules ``roots`` (names) import, transitively, whose files lie
    in this package's folder or one of the folders ``within``; modules named in ``exclude`` are
    neither included nor followed; ``top_level``: only the imports run at import time."""
    dirs = [_PACKAGE_DIR] + [Path(d).resolve() for d in within]
    out: dict[str, Path] = {}
    todo = list(roots)
    seen = set(exclude) | set(KEY_MODULES)
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        if ":" in name:  # from X import Y: X counts unless Y is a module of its own
            base, _, attr = name.partition(":")
            if _origin(f"{base}.{attr}")[0] is None and base not in seen:
                todo.append(base)
            continue
        path, is_package = _origin(name)
        if path is None or path.suffix != ".py" or not any(d == path.parent or d in path.parents for d in dirs):
            continue
        out[name] = path
        todo.extend(sorted(set(_imported_names(path, name, is_package, top_level)) - seen))
    return out


def _relative(path: Path) -> str:
    try:
        return "aliasing/" + path.relative_to(_PACKAGE_DIR).as_posix()
    except ValueError:
        return str(path)


def _digest_files(files: dict) -> tuple[str, dict]:
    rec = {_relative(p): file_sha256(p) for p in files.values()}
    h = hashlib.sha256("\n".join(f"{k} {v}" for k, v in sorted(rec.items())).encode())
    return h.hexdigest(), rec


def _method_modules() -> set:
    """The modules of every registered method (filters and peer families): each is its own
    method's code, never the shared frame path."""
    from aliasing.filters.registry import descriptors
    from aliasing.methods import families

    mods = {d.module for d in descriptors().values() if d.module}
    mods |= {getattr(f.draw, "__module__", "") for f in families().values()}
    return {m for m in mods if m}


def _code_digest(fn) -> str:
    """The source of a function (a script's or notebook cell's filter), else its code objects."""
    fn = getattr(fn, "py_func", fn)  # a numba dispatcher: its Python function
    try:
        return hashlib.sha256(inspect.getsource(fn).encode()).hexdigest()
    except (OSError, TypeError):
        pass
    code = getattr(fn, "__code__", None)
    if code is None:
        return hashlib.sha256(repr(fn).encode()).hexdigest()
    h = hashlib.sha256()

    def walk(c):
        h.update(c.co_code)
        for k in c.co_consts:
            walk(k) if inspect.iscode(k) else h.update(repr(k).encode())
        h.update(repr(c.co_names).encode())

    walk(code)
    return h.hexdigest()


def _plugin_dirs() -> list:
    from aliasing.plugins import loaded_plugins

    return [Path(p.root) for p in loaded_plugins() if p.root]


def _method_files(name: str) -> tuple[str, dict]:
    """(digest, files) of a method's own code."""
    from aliasing.methods import parse_method

    m = parse_method(name)
    if m.kind == "reference":  # the ground truth is the shared frame path itself
        return hashlib.sha256(b"reference").hexdigest(), {}
    if m.kind == "peer":
        module = getattr(m.family.draw, "__module__", "")
        digest, files = _digest_files(source_closure([module]))
        from aliasing.components import COMPONENTS

        versions = {}
        for mod in COMPONENTS.get(m.family.component, ("", ()))[1]:
            try:
                versions[mod] = metadata.version(mod)
            except metadata.PackageNotFoundError:
                versions[mod] = "absent"
        extra = ";".join(f"{k}={v}" for k, v in sorted(versions.items()))
        return hashlib.sha256(f"{digest} {extra}".encode()).hexdigest(), {**files, **{f"<{k}>": v for k, v in versions.items()}}
    from aliasing.filters import get_descriptor
    from aliasing.plugins import loaded_plugins

    d = get_descriptor(m.name)
    for p in loaded_plugins():  # a plug-in file: the text it was run from, and what that imports
        if p.module == d.module and p.kind == "file":
            p.check_current()  # edited since: this process would not run the file as it is
            digest, files = _digest_files(source_closure(sorted(names_imported_by(p.text, p.module)), within=[p.root]))
            own = {f"<plug-in file {p.file}>": p.sha256}
            return hashlib.sha256(f"{p.sha256} {digest}".encode()).hexdigest(), {**files, **own}
    path, _ = _origin(d.module) if d.module not in ("", "__main__", "__mp_main__") else (None, False)
    if path is None:  # defined in a script or a notebook: the source of its functions, and its declared fields
        parts = [_code_digest(getattr(d, k)) for k in ("sample", "shade", "view") if getattr(d, k) is not None]
        parts.append(repr(sorted((k, repr(v)) for k, v in vars(d).items() if not callable(v))))
        digest = hashlib.sha256("\n".join(parts).encode()).hexdigest()
        return digest, {f"<{d.module or 'script'}:{m.name}>": digest}
    # another method's module that this one imports is part of this method's code
    return _digest_files(source_closure([d.module], within=_plugin_dirs()))


def method_fingerprint(name: str) -> Fingerprint:
    """The `Fingerprint` of the cells of method ``name`` (a filter, "reference" or a peer), made
    from the files as they are now."""
    method_digest, files = _method_files(name)
    common_digest, common = _digest_files(source_closure(COMMON_ROOTS, exclude=_method_modules()))
    libs = library_versions()
    blob = f"{method_digest}\n{common_digest}\n" + "\n".join(f"{k}={v}" for k, v in sorted(libs.items()))
    return Fingerprint(name, hashlib.sha256(blob.encode()).hexdigest()[:16], method_digest[:16], common_digest[:16], libs,
                       {**common, **files})


def kernel_digest(py_file) -> str | None:
    """The digest of a package module's compiled-kernel closure: its file and every package module
    it imports at import time, transitively (a compiled function reads only module-level names, and
    numba inlines callees from other files into its cached machine code); None for a file outside
    the package. `aliasing.jit.PackageCacheLocator` keys numba's on-disk cache by it."""
    path = Path(py_file).resolve()
    try:
        rel = path.relative_to(_PACKAGE_DIR)
    except ValueError:
        return None
    return _kernel_digest(path, rel, path.stat().st_mtime_ns)


@lru_cache(maxsize=256)
def _kernel_digest(path: Path, rel: Path, mtime_ns: int) -> str:
    parts = ("aliasing",) + rel.with_suffix("").parts
    module = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
    return _digest_files(source_closure([module], top_level=True) or {module: path})[0]
