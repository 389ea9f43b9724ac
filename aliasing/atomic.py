"""Atomic writes: a result on disk is either the old file or the whole new one, never a part.

Every writer goes through `atomic_path`: write to a temporary file beside the target (same
folder, so the rename cannot cross file systems), then `os.replace` it over the target, which
POSIX makes atomic. mkstemp creates 0600 files; the rename gives them the permissions an ordinary
``open`` would (0666 less the umask).
"""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

__all__ = ["atomic_path", "write_atomic"]


@contextmanager
def atomic_path(path):
    """Yield a temporary path (str) beside ``path`` to write; on success it replaces ``path``, on
    an exception it is removed and ``path`` is left as it was."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=str(path.parent))
    os.close(fd)
    try:
        yield tmp
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_atomic(path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically, flushed to disk before the rename."""
    with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
