"""The project's own Wavefront OBJ reader: positions, texture coordinates and polygon faces.

Why not meshio: it takes ``vt`` in file order whatever a face's ``v/vt`` indices say (wrong uv at
every seam of a modeller's file), drops faces of 5+ corners and 1-component ``vt``, and refuses
valid files (more ``vt`` than ``v``, relative indices) with its internals' messages.

What is read (everything else, ``vn`` included, only counted or ignored):

- ``v x y z [w]`` (a trailing weight or vertex colour is ignored), ``vt u [v [w]]`` (a missing
  ``v`` is 0, ``w`` is ignored), ``vn`` (counted, so that ``v//vn`` and ``v/vt/vn`` indices are
  checked), ``f`` with corners ``v``, ``v/vt``, ``v//vn`` or ``v/vt/vn``;
- indices are 1-based, or negative: relative to the statements read so far (-1 the latest);
  0 and indices beyond what the file has defined by that line are refused, naming the line;
- a polygon of n >= 4 corners is split into the fan (0, i, i + 1): exact for convex (and planar)
  polygons, as modellers write them; a non-convex polygon's fan overlaps itself;
- one mesh vertex per distinct (v, vt) pair the faces use, so a position with several texture
  coordinates (a seam) becomes several vertices, ordered by (v, vt); unused positions are dropped;
- v's direction: OBJ's ``vt`` has v = 0 at the image's *bottom* row (the OBJ habit that
  `aliasing export` writes), ours at the top, so the mesh's uv is (u, 1 - v);
- ``\\`` at a line's end continues it; ``#`` starts a comment; ``o``, ``g``, ``s``, ``usemtl``,
  ``mtllib``, lines (``l``), points (``p``) and free-form statements are ignored (the texture
  comes from the scene).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from aliasing.errors import GeometryError
from aliasing.limits import MAX_TRIANGLES
from aliasing.geometry.mesh import Mesh

__all__ = ["read_obj"]


def _lines(text: str):
    """(line number, statement) pairs: comments removed, ``\\`` continuations joined."""
    pending, start = "", 0
    for n, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0].rstrip()
        if not pending:
            start = n
        if line.endswith("\\"):
            pending += line[:-1] + " "
            continue
        line, pending = pending + line, ""
        if line.strip():
            yield start, line
    if pending.strip():
        yield start, pending


def _index(tok: str, count: int, what: str, where: str, n_line: int) -> int:
    """A 0-based index from an OBJ index token (1-based, or negative: relative to ``count``)."""
    try:
        k = int(tok)
    except ValueError:
        raise GeometryError(f"{where}:{n_line}: face {what} index {tok!r} is not a whole number; write f v/vt/vn with integers") from None
    if k == 0:
        raise GeometryError(f"{where}:{n_line}: face {what} index 0 is not valid (OBJ indices start at 1, or count back from -1)")
    i = k - 1 if k > 0 else count + k
    if not 0 <= i < count:
        raise GeometryError(f"{where}:{n_line}: face {what} index {k} is out of range: {count} {what} defined before this line")
    return i


def _numbers(parts, lo: int, hi: int, what: str, where: str, n_line: int) -> list:
    vals = parts[1:]
    if not lo <= len(vals) or (hi and len(vals) > hi):
        want = f"{lo}" if lo == hi else f"{lo} to {hi}" if hi else f"at least {lo}"
        raise GeometryError(f"{where}:{n_line}: {what} needs {want} numbers, got {len(vals)}")
    try:
        out = [float(x) for x in vals]
    except ValueError:
        raise GeometryError(f"{where}:{n_line}: {what} holds {' '.join(vals)!r}, not numbers") from None
    if not all(np.isfinite(out)):
        raise GeometryError(f"{where}:{n_line}: {what} holds a NaN or inf ({' '.join(vals)}); every value must be finite")
    return out


def read_obj(path, *, need_uv: bool | None = None) -> Mesh:
    """The triangle mesh of an OBJ file (the rules in the module's docstring).

    ``need_uv``: True when nothing else will give the mesh texture coordinates (no proxy): a face
    corner without ``vt`` is refused, naming its line; False (a proxy will assign them): corners
    without ``vt`` get (0, 0); None: refused only where some corners have ``vt`` and others not
    (a file without any ``vt`` gets zeros). A file without faces is refused.
    """
    p = Path(path)
    where = str(p)
    try:
        text = p.read_bytes().decode("utf-8", errors="replace").removeprefix("\ufeff")  # a BOM would hide the first v
    except OSError as e:
        raise GeometryError(f"cannot read mesh file {where!r} ({e.strerror or e}); check the path and its permissions") from None
    pos, tex, n_normals = [], [], 0
    keys, tris = [], []  # keys: (v, vt) of each corner in order; tris: corner indices into keys
    first_without = first_with = None
    for n_line, line in _lines(text):
        parts = line.split()
        op = parts[0]
        if op == "v":
            pos.append(_numbers(parts, 3, 0, "v", where, n_line)[:3])
        elif op == "vt":
            t = _numbers(parts, 1, 3, "vt", where, n_line)
            tex.append((t[0], t[1] if len(t) > 1 else 0.0))
        elif op == "vn":
            _numbers(parts, 3, 3, "vn", where, n_line)
            n_normals += 1
        elif op == "f":
            corners = parts[1:]
            if len(corners) < 3:
                raise GeometryError(f"{where}:{n_line}: a face needs at least 3 corners, got {len(corners)}")
            base = len(keys)
            for c in corners:
                f = c.split("/")
                if len(f) > 3 or not f[0]:
                    raise GeometryError(f"{where}:{n_line}: face corner {c!r} is not v, v/vt, v//vn or v/vt/vn")
                iv = _index(f[0], len(pos), "v", where, n_line)
                it = _index(f[1], len(tex), "vt", where, n_line) if len(f) > 1 and f[1] else -1
                if len(f) > 2 and f[2]:
                    _index(f[2], n_normals, "vn", where, n_line)
                if it < 0:
                    first_without = first_without or n_line
                else:
                    first_with = first_with or n_line
                keys.append((iv, it))
            tris += [(base, base + i, base + i + 1) for i in range(1, len(corners) - 1)]
            if len(tris) > MAX_TRIANGLES:
                raise GeometryError(f"mesh file {where!r} has more than {MAX_TRIANGLES} triangles (the limit); simplify the mesh")
    if not tris:
        raise GeometryError(f"mesh file {where!r} has no faces (f lines): nothing to draw; give a mesh with polygons")
    if first_without and (need_uv or (need_uv is None and first_with)):
        why = "no proxy gives it texture coordinates" if need_uv else f"other faces have them (line {first_with})"
        raise GeometryError(f"{where}:{first_without}: a face corner has no vt (texture coordinate index) and {why}; "
                            f"write f v/vt, or add proxy = \"cylinder\", \"sphere\" or \"cube\" to the object")
    k = np.asarray(keys, dtype=np.int64)
    uniq, inverse = np.unique(k, axis=0, return_inverse=True)  # one vertex per (v, vt) pair, ordered by (v, vt)
    tv = np.asarray(tex, dtype=np.float64).reshape(-1, 2)
    uv = np.zeros((len(uniq), 2))
    has = uniq[:, 1] >= 0
    uv[has, 0] = tv[uniq[has, 1], 0]
    uv[has, 1] = 1.0 - tv[uniq[has, 1], 1]  # OBJ's v = 0 is the bottom row, ours the top
    positions = np.asarray(pos, dtype=np.float64).reshape(-1, 3)[uniq[:, 0]]
    return Mesh(positions, uv, inverse.reshape(-1)[np.asarray(tris, dtype=np.int64)])
