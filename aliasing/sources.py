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
    """{distribution: version} of `LIBRARIES` and Python ("absent" for one not installed); read
    once per process (every row records them)."""
    return dict(_library_versions())


@lru_cache(maxsize=1)
def _library_versions() -> dict:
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


#: Folders of code that counts as a method's own beside the package's: loaded plug-in files'
#: folders (`add_code_root`); numba's cache keys their kernels by content too.
CODE_ROOTS: list = []


def add_code_root(folder) -> None:
    """Count the modules in ``folder`` (a plug-in file's) as code: closures follow imports into
    it and `kernel_digest` keys its kernels."""
    d = Path(folder).resolve()
    if d not in CODE_ROOTS:
        CODE_ROOTS.append(d)


@lru_cache(maxsize=1)
def _installed_prefixes() -> tuple:
    """The folders installed libraries live in (site-packages, the interpreter's prefixes)."""
    import sysconfig

    paths = {sysconfig.get_paths().get(k) for k in ("purelib", "platlib", "stdlib", "platstdlib")}
    paths |= {sys.prefix, sys.base_prefix, sys.exec_prefix}
    return tuple(sorted({Path(p).resolve() for p in paths if p}))


def _inside(path: Path, dirs) -> bool:
    """Whether ``path`` lies in one of ``dirs``, and not in an installed-libraries folder inside
    that one (a virtual environment kept in a plug-in's project folder is not the plug-in)."""
    for d in dirs:
        if d == path.parent or d in path.parents:
            if not any((e == path.parent or e in path.parents) and d in e.parents for e in _installed_prefixes()):
                return True
    return False


def source_closure(roots, *, within=(), exclude=(), top_level: bool = False) -> dict:
    """{module name: file} of the modules ``roots`` (names) import, transitively, whose files lie
    in this package's folder, a plug-in's (`CODE_ROOTS`) or one of the folders ``within`` (a root
    outside them still counts itself); modules named in ``exclude`` are neither included nor
    followed; ``top_level``: only the imports run at import time. A name whose top-level package
    lies outside those folders is not looked into (no third-party submodule is imported)."""
    dirs = [PACKAGE_DIR] + list(CODE_ROOTS) + [Path(d).resolve() for d in within]
    out: dict[str, Path] = {}
    todo = list(roots)
    asked = set(roots)
    seen = set(exclude) | set(KEY_MODULES)
    tops: dict = {}

    def top_inside(name: str) -> bool:
        top = name.split(".")[0]
        if top not in tops:
            path, is_package = module_origin(top)
            tops[top] = path is not None and _inside(path, dirs)
        return tops[top]

    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        if ":" in name:  # from X import Y: X counts unless Y is a module of its own
            base, _, attr = name.partition(":")
            if top_inside(base) and module_origin(f"{base}.{attr}")[0] is None and base not in seen:
                todo.append(base)
            continue
        if name not in asked and not top_inside(name):
            continue
        path, is_package = module_origin(name)
        if path is None or path.suffix != ".py" or (name not in asked and not _inside(path, dirs)):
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
    """The digest of a module's compiled-kernel closure: its file and every module of the package
    or of its plug-in folder (`CODE_ROOTS`) it imports at import time, transitively (a compiled
    function reads only module-level names, and numba inlines callees from other files into its
    cached machine code); None for a file elsewhere. `aliasing.jit.PackageCacheLocator` keys
    numba's on-disk cache by it."""
    path = Path(py_file).resolve()
    if not _inside(path, [PACKAGE_DIR] + list(CODE_ROOTS)):
        return None
    return _kernel_digest(path, path.stat().st_mtime_ns, path.stat().st_size, tuple(CODE_ROOTS))


def module_name_of(path: Path) -> str | None:
    """The module name a package or plug-in file is imported as (None if it is not loaded)."""
    for name, mod in list(sys.modules.items()):
        f = getattr(mod, "__file__", None)
        if f and Path(f).resolve() == path:
            return name
    try:
        rel = path.relative_to(PACKAGE_DIR)
    except ValueError:
        return None
    parts = ("aliasing",) + rel.with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


@lru_cache(maxsize=256)
def _kernel_digest(path: Path, mtime_ns: int, size: int, roots: tuple) -> str:
    module = module_name_of(path)
    closure = source_closure([module], top_level=True) if module else {}
    return digest_files(closure or {str(path): path})[0]
