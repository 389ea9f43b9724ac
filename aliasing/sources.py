"""Source digests: the files a module's code comes from, found by reading its ``import``
statements, and their content digests; the versions of the libraries that move numbers.

The low layer under `aliasing.fingerprint` (which names the code behind a study cell) and under
numba's kernel cache (`aliasing.jit.PackageCacheLocator`); it imports nothing of the package.
Files are digested by content (SHA-256), never by time stamp.
"""

from __future__ import annotations

import ast
import hashlib
import importlib.util
import platform
import sys
from functools import lru_cache
from importlib import metadata
from pathlib import Path

__all__ = ["file_sha256", "library_versions", "module_origin", "names_imported_by", "source_closure", "digest_files", "kernel_digest",
           "LIBRARIES", "KEY_MODULES", "PACKAGE_DIR"]

#: The distributions whose version can move a cell's numbers: the array and compiler stack, image
#: I/O and the texture peer, SSIM, FLIP and the colour transforms.
LIBRARIES = ("numpy", "numba", "llvmlite", "OpenImageIO", "scikit-image", "flip-evaluator", "colour-science")
#: The modules that make keys and load plug-ins: they compute no number, so no closure follows them
#: (a plug-in's loader reaches the registry, and that every filter).
KEY_MODULES = ("aliasing.sources", "aliasing.fingerprint", "aliasing.plugins")
#: The package's folder: module closures stay inside it (and inside a plug-in's own folder).
PACKAGE_DIR = Path(__file__).resolve().parent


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


def module_origin(name: str):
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
    dirs = [PACKAGE_DIR] + [Path(d).resolve() for d in within]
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
            if module_origin(f"{base}.{attr}")[0] is None and base not in seen:
                todo.append(base)
            continue
        path, is_package = module_origin(name)
        if path is None or path.suffix != ".py" or not any(d == path.parent or d in path.parents for d in dirs):
            continue
        out[name] = path
        todo.extend(sorted(set(_imported_names(path, name, is_package, top_level)) - seen))
    return out


def _relative(path: Path) -> str:
    try:
        return "aliasing/" + path.relative_to(PACKAGE_DIR).as_posix()
    except ValueError:
        return str(path)


def digest_files(files: dict) -> tuple[str, dict]:
    rec = {_relative(p): file_sha256(p) for p in files.values()}
    h = hashlib.sha256("\n".join(f"{k} {v}" for k, v in sorted(rec.items())).encode())
    return h.hexdigest(), rec


def kernel_digest(py_file) -> str | None:
    """The digest of a package module's compiled-kernel closure: its file and every package module
    it imports at import time, transitively (a compiled function reads only module-level names, and
    numba inlines callees from other files into its cached machine code); None for a file outside
    the package. `aliasing.jit.PackageCacheLocator` keys numba's on-disk cache by it."""
    path = Path(py_file).resolve()
    try:
        rel = path.relative_to(PACKAGE_DIR)
    except ValueError:
        return None
    return _kernel_digest(path, rel, path.stat().st_mtime_ns)


@lru_cache(maxsize=256)
def _kernel_digest(path: Path, rel: Path, mtime_ns: int) -> str:
    parts = ("aliasing",) + rel.with_suffix("").parts
    module = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
    return digest_files(source_closure([module], top_level=True) or {module: path})[0]
