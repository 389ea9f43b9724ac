"""Tessellate the Utah teapot's Bezier patches into ``teapot.obj`` (the shipped proxy-mapping target).

Run ``python studies/meshes/make_teapot.py [N]`` (N x N quads per patch, default 8) to rewrite
``teapot.obj`` beside this file; the output is deterministic, and ``tests/test_examples.py`` checks
that the committed OBJ is what this script makes.

Data: ``teapot_newell.txt`` holds Martin Newell's teapot (1975) in the customary text layout: the
patch count (32), one line of 16 one-based control-point indices per bicubic Bezier patch (rows
of 4, the patch's (s, t) grid), the point count (306), one ``x,y,z`` line per control point (z up,
the spout along +x). The numbers are the public-domain set as distributed with the University of
Utah's graphics data and reproduced in Crow 1987; the 4 patches of the bottom were added to
Newell's 28 later (they are in every distributed copy). Four points (205, 206, 216, 223) are in the
set but no patch uses them.

What the script writes (``teapot.obj``): the teapot turned y-up (x, y, z) -> (x, z, -y), its body axis
on the y axis and the middle of its height at the origin (so the proxies, centred at the origin with
their axis along y, enclose it); each patch evaluated on an (N + 1) x (N + 1) grid of (s, t); vertices
on shared patch edges welded (positions rounded to 1e-6); triangles that collapse on the lid's and
the bottom's poles dropped. No ``vt``: the scenes give it texture coordinates through a proxy.
The surface is not closed: the spout's and the handle's ends and the gap between the lid and the
rim stay open, as in the patch data (the spout and the handle pierce the body untrimmed).

References
----------
.. [1] M. E. Newell, "The Utilization of Procedure Models in Digital Image Synthesis", PhD thesis,
   University of Utah, 1975.
.. [2] F. C. Crow, "The Origins of the Teapot", IEEE Computer Graphics and Applications 7(1), 1987,
   pp. 8-19.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
DATA = HERE / "teapot_newell.txt"
OBJ = HERE / "teapot.obj"
HEIGHT = 3.15  # the data's z range: bottom at 0, the lid's knob at 3.15


def read_patches(path: Path = DATA):
    """(32, 16) zero-based control-point indices and (306, 3) control points, as in the file."""
    lines = [ln.strip() for ln in path.read_text().splitlines() if ln.strip()]
    n_patches = int(lines[0])
    patches = np.array([[int(x) for x in ln.split(",")] for ln in lines[1:1 + n_patches]]) - 1
    n_points = int(lines[1 + n_patches])
    points = np.array([[float(x) for x in ln.split(",")] for ln in lines[2 + n_patches:2 + n_patches + n_points]])
    if patches.shape != (n_patches, 16) or points.shape != (n_points, 3) or patches.min() < 0 or patches.max() >= n_points:
        raise ValueError(f"{path}: expected {n_patches} lines of 16 indices in 1..{n_points} and {n_points} x,y,z lines")
    return patches, points


def bernstein(t: np.ndarray) -> np.ndarray:
    """The cubic Bernstein basis at t, shape (len(t), 4)."""
    t = np.asarray(t, float)[:, None]
    return np.concatenate([(1 - t) ** 3, 3 * t * (1 - t) ** 2, 3 * t ** 2 * (1 - t), t ** 3], axis=1)


def patch_grid(control: np.ndarray, n: int) -> np.ndarray:
    """One bicubic patch (4 x 4 x 3 control points, [row, col]) on an (n + 1) x (n + 1) grid."""
    b = bernstein(np.linspace(0.0, 1.0, n + 1))
    return np.einsum("ai,bj,ijk->abk", b, b, control)


def to_y_up(p: np.ndarray) -> np.ndarray:
    """(x, y, z) z-up -> (x, z - HEIGHT / 2, -y): right-handed, y up, mid-height at the origin."""
    return np.stack([p[:, 0], p[:, 2] - HEIGHT / 2, -p[:, 1]], axis=1)


def tessellate(n: int = 8):
    """Welded positions (V, 3) and triangles (T, 3) of the teapot, y-up (see the module notes)."""
    patches, points = read_patches()
    pos, tris = [], []
    for k, idx in enumerate(patches):
        g = patch_grid(points[idx].reshape(4, 4, 3), n).reshape(-1, 3)
        i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
        a = (i * (n + 1) + j).ravel() + k * (n + 1) ** 2
        b, c, d = a + 1, a + n + 1, a + n + 2
        pos.append(g)
        tris.append(np.concatenate([np.stack([a, c, d], 1), np.stack([a, d, b], 1)]))
    pos, tris = to_y_up(np.concatenate(pos)), np.concatenate(tris)
    # weld: patches sharing an edge evaluate the same 4 control points there
    key = np.round(pos, 6) + 0.0  # + 0.0 folds -0.0 into 0.0
    uniq, inverse = np.unique(key, axis=0, return_inverse=True)
    tris = inverse.reshape(-1)[tris]
    keep = (tris[:, 0] != tris[:, 1]) & (tris[:, 1] != tris[:, 2]) & (tris[:, 0] != tris[:, 2])
    return uniq, tris[keep]


def write_obj(path: Path, positions: np.ndarray, triangles: np.ndarray, n: int) -> None:
    lines = [f"# Utah teapot (Newell 1975, 32 Bezier patches), {n} x {n} quads per patch, y up, mid-height at the origin",
             "# written by studies/meshes/make_teapot.py from teapot_newell.txt; do not edit by hand"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in positions]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in triangles]
    tmp = path.with_suffix(".obj.tmp")
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(path)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    n = int(argv[0]) if argv else 8
    positions, triangles = tessellate(n)
    write_obj(OBJ, positions, triangles, n)
    print(f"{OBJ}: {len(positions)} vertices, {len(triangles)} triangles")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
