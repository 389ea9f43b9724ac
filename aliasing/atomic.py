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

from aliasing.errors import OutputError

__all__ = ["atomic_path", "write_atomic", "check_output", "atomic_dir"]


def _why(e: OSError) -> str:
    return e.strerror or str(e)


def check_output(path, what: str = "output", *, create: bool = True) -> Path:
    """Refuse, before any work, an output file that cannot be written: a folder in its place, a
    file where a folder of its path should be, a folder that cannot be created or written.
    Missing folders are created (``create``). Returns the path."""
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"{what} {str(path)!r} is a folder; give a file name inside it (e.g. {str(path / ('out' + (path.suffix or '.png')))!r})")
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise OutputError(f"{what} {str(path)!r} lies under {str(parent)!r}, which is a file, not a folder; choose another path")
            break
    if create:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise OutputError(f"{what}: cannot create the folder {str(path.parent)!r} ({_why(e)}); choose another path") from None
    elif not path.parent.is_dir():
        raise OutputError(f"{what}: the folder {str(path.parent)!r} does not exist; create it or choose another path")
    try:
        fd, probe = tempfile.mkstemp(prefix=".write-test.", dir=str(path.parent))
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise OutputError(f"{what}: the folder {str(path.parent)!r} is not writable ({_why(e)}); choose another path") from None
    return path


@contextmanager
def atomic_path(path):
    """Yield a temporary path (str) beside ``path`` to write; on success it replaces ``path``, on
    an exception it is removed and ``path`` is left as it was."""
    path = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=str(path.parent))
    except OSError as e:
        raise OutputError(f"cannot write {str(path)!r}: {_why(e)} (is {str(path.parent)!r} a writable folder?); choose another path") from None
    os.close(fd)
    try:
        yield tmp
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        try:
            os.replace(tmp, path)
        except OSError as e:
            raise OutputError(f"cannot write {str(path)!r}: {_why(e)}; choose another path") from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_atomic(path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically, flushed to disk before the rename."""
    with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())


@contextmanager
def atomic_dir(path):
    """Yield a temporary folder (Path) beside ``path`` to fill; on success it replaces ``path``
    (the old folder is moved aside first and removed after), on an exception it is removed and
    ``path`` is left as it was. Used for a report's figures, swapped together with its HTML."""
    import shutil

    path = Path(path)
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", dir=str(path.parent)))
    except OSError as e:
        raise OutputError(f"cannot write the folder {str(path)!r}: {_why(e)}; choose another path") from None
    try:
        yield tmp
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o777 & ~umask)
        old = None
        if path.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{path.name}.old.", dir=str(path.parent)))
            os.replace(path, old / "d")
        os.replace(tmp, path)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


def stale_temporaries(folder, patterns=(".*.json", ".*.parquet", ".*.csv", ".*.png", ".*.svg", ".*.html", ".write-test*")):
    """Remove the temporary files a killed writer left in ``folder`` (`atomic_path`'s
    ``.NAME.xxxxxxxx.SUFFIX``); returns how many. Call it only while holding the folder's lock."""
    import re

    n = 0
    folder = Path(folder)
    if not folder.is_dir():
        return 0
    tmp_name = re.compile(r"^\..+\.[a-z0-9_]{8}(\.[A-Za-z0-9]+)?$")
    for pattern in patterns:
        for p in folder.glob(pattern):
            if p.is_file() and (tmp_name.match(p.name) or p.name.startswith(".write-test")):
                try:
                    p.unlink()
                    n += 1
                except OSError:
                    pass
    return n
