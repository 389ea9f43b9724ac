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

import hashlib
import inspect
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
        digest, files = digest_files(source_closure([module]))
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
        return hashlib.sha256(f"{digest} {extra}".encode()).hexdigest(), {**files, **{f"<{k}>": v for k, v in versions.items()}}
    from aliasing.filters import get_descriptor
    from aliasing.plugins import loaded_plugins

    d = get_descriptor(m.name)
    for p in loaded_plugins():  # a plug-in file: the text it was run from, and what that imports
        if p.module == d.module and p.kind == "file":
            p.check_current()  # edited since: this process would not run the file as it is
            digest, files = digest_files(source_closure(sorted(names_imported_by(p.text, p.module)), within=[p.root]))
            own = {f"<plug-in file {p.file}>": p.sha256}
            return hashlib.sha256(f"{p.sha256} {digest}".encode()).hexdigest(), {**files, **own}
    path, _ = module_origin(d.module) if d.module not in ("", "__main__", "__mp_main__") else (None, False)
    if path is None:  # defined in a script or a notebook: the source of its functions, and its declared fields
        parts = [_code_digest(getattr(d, k)) for k in ("sample", "shade", "view") if getattr(d, k) is not None]
        parts.append(repr(sorted((k, repr(v)) for k, v in vars(d).items() if not callable(v))))
        digest = hashlib.sha256("\n".join(parts).encode()).hexdigest()
        return digest, {f"<{d.module or 'script'}:{m.name}>": digest}
    # another method's module that this one imports is part of this method's code
    return digest_files(source_closure([d.module], within=_plugin_dirs()))


def method_fingerprint(name: str) -> Fingerprint:
    """The `Fingerprint` of the cells of method ``name`` (a filter, "reference" or a peer), made
    from the files as they are now."""
    method_digest, files = _method_files(name)
    common_digest, common = digest_files(source_closure(COMMON_ROOTS, exclude=_method_modules()))
    libs = library_versions()
    blob = f"{method_digest}\n{common_digest}\n" + "\n".join(f"{k}={v}" for k, v in sorted(libs.items()))
    return Fingerprint(name, hashlib.sha256(blob.encode()).hexdigest()[:16], method_digest[:16], common_digest[:16], libs,
                       {**common, **files})
