"""Optional components: what each feature imports beyond the core, and the one-line error a
user gets when it is missing.

The core (rendering, studies, reports) imports its dependencies at module level; a few features
load theirs when used, some through another library's optional path (trame-pyvista starts its
server through ``nest_asyncio2`` without declaring it). Each such feature lists its modules here
once: `require` checks them before the feature starts, and the tests check that every module
listed resolves from a distribution that ``pyproject.toml`` declares (tests/test_dependencies.py).
"""

from __future__ import annotations

import importlib.util

from aliasing.errors import MissingComponentError

__all__ = ["COMPONENTS", "require", "missing"]

#: feature -> (what it is for, modules it needs, the pip requirement that brings them)
COMPONENTS = {
    "views": ("the 3D footprint views", ("pyvista", "vtk"), "pip install -e ."),
    "html": ("the views' interactive vtk.js page (--html, and the report's interactive views)",
             ("trame_pyvista", "trame_vtk", "trame", "nest_asyncio2"), "pip install -e ."),
    "gl": ("the gl: peer methods (OpenGL through moderngl on Mesa llvmpipe)", ("moderngl",), "pip install -e '.[peers]'"),
    "oiio": ("the oiio: peer methods (OpenImageIO's TextureSystem)", ("OpenImageIO",), "pip install -e ."),
    "mitsuba": ("the mitsuba: peer methods (Mitsuba 3)", ("mitsuba",), "pip install -e '.[peers]'"),
}


def missing(feature: str) -> list[str]:
    """The modules of ``feature`` that cannot be imported here."""
    return [m for m in COMPONENTS[feature][1] if not _importable(m)]


def _importable(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):  # a module blocked in sys.modules, or a broken package
        return False


def require(feature: str) -> None:
    """Raise `MissingComponentError` (one line: what is missing, for what, and the install
    command) unless every module ``feature`` needs can be imported."""
    gone = missing(feature)
    if gone:
        what, _, fix = COMPONENTS[feature]
        raise MissingComponentError(f"{what} need{'s' if len(gone) == 1 else ''} the Python module"
                                    f"{'s' if len(gone) > 1 else ''} {', '.join(repr(m) for m in gone)}, which "
                                    f"{'is' if len(gone) == 1 else 'are'} not installed: run `{fix}` "
                                    f"(or `pip install {' '.join(_dist(m) for m in gone)}`)")


def _dist(module: str) -> str:
    return {"trame_pyvista": "trame-pyvista", "trame_vtk": "trame-vtk"}.get(module, module)
