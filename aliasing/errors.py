"""Exceptions raised at the edges of the toolkit (scene files, CLI, public functions).

Every message names the offending field or argument and says how to fix it, so that a user never
meets a traceback from deep inside numpy. Inside the pipeline, types are trusted.
"""

from __future__ import annotations

import difflib

__all__ = [
    "AliasingError",
    "SceneError",
    "TextureError",
    "FilterError",
    "GeometryError",
    "CameraError",
    "MissingComponentError",
    "StudyError",
    "ResultsError",
    "ReportError",
    "OutputError",
    "AlignmentError",
    "ViewError",
    "SchedulerError",
    "PluginError",
    "suggest",
]


class AliasingError(Exception):
    """Base class of every error the toolkit raises on purpose."""


class SceneError(AliasingError, ValueError):
    """A scene file or scene value is malformed (unknown key, wrong type, out of range)."""


class CameraError(AliasingError, ValueError):
    """A camera parameter is out of range."""


class GeometryError(AliasingError, ValueError):
    """A mesh or primitive parameter is malformed (shape, NaN, index out of range)."""


class TextureError(AliasingError, ValueError):
    """A texture cannot be read, written or built as asked."""


class FilterError(AliasingError, ValueError):
    """An unknown filter or filter option, or filter inputs of the wrong shape."""


class MissingComponentError(AliasingError, ImportError):
    """A feature needs a Python module that is not installed (`aliasing.components`)."""


class StudyError(AliasingError, ValueError):
    """A study file is malformed, or a study is too large to start without ``--yes``."""


class ResultsError(AliasingError, OSError):
    """The results directory cannot be used (read-only, locked by another study, corrupt)."""


class ReportError(AliasingError, ValueError):
    """A report cannot be written (no results, bad output path)."""


class ViewError(AliasingError, ValueError):
    """A view cannot be made as asked (pixel outside the image or not on any object)."""


class SchedulerError(AliasingError, ConnectionError):
    """A Dask scheduler cannot be reached at the address given."""


class OutputError(AliasingError, OSError):
    """An output file cannot be written where it was asked for (missing or read-only folder, a
    folder in the file's place, a file in a folder's place)."""


class AlignmentError(AliasingError, ValueError):
    """A frame made elsewhere (a peer's, or one given to ``aliasing score``) does not line up with
    the scene: wrong size, mirrored, flipped, shifted, sRGB-encoded (`aliasing.alignment`)."""


class PluginError(AliasingError, ImportError):
    """A plug-in (``--plugin``, a study's or scene's ``plugins``, an entry point) cannot be found,
    failed to import, or cannot be sent to a study's worker processes."""


def suggest(name: str, valid) -> str:
    """Return ``" (did you mean 'x'?)"`` for the closest valid name, or ``""``.

    Examples
    --------
    >>> suggest("bilinaer", ["point", "bilinear"])
    " (did you mean 'bilinear'?)"
    """
    valid = [str(v) for v in valid]
    if str(name) in valid:  # a valid name refused for another reason: no "did you mean" itself
        return ""
    close = difflib.get_close_matches(str(name), valid, n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""
