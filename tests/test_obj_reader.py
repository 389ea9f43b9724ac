"""The OBJ reader (`aliasing.geometry.obj`, issue 36): v/vt indices honoured (seams, relative
indices, vt not in v's order), polygons fanned, 1- and 3-component vt, bad indices refused naming
the line. The oracle: a hand-written file whose uv is an affine function of position on each face,
so the rasterizer's uv at every covered pixel centre is known exactly."""

from __future__ import annotations

import numpy as np
import pytest

from aliasing.cli import main
from aliasing.errors import GeometryError
from aliasing.geometry import mappings
from aliasing.raster import rasterize
from conftest import pixel_camera

W = H = 32
Z = 5.0


def world(c, r):
    """The world point `pixel_camera` shows at pixel coordinates (c, r), at depth Z."""
    return (W / 2 - c, H / 2 - r, Z)


def uv_a(c, r):  # the quad: cols 2..14, rows 4..20
    return (c - 2) / 12, (r - 4) / 16


def uv_b(c, r):  # the pentagon, right of the quad: its own layout, so the shared edge is a seam
    return 0.5 + (c - 14) / 28, 0.5 * (r - 4) / 16


QUAD = [(2, 4), (14, 4), (14, 20), (2, 20)]
PENTAGON = [(14, 4), (28, 4), (30, 12), (28, 20), (14, 20)]
TRIANGLE = [(4, 24), (12, 24), (8, 30)]  # one 1-component vt: u = 0.25, OBJ v = 0 -> our v = 1


def obj_text() -> str:
    """The file: positions shared by the quad and the pentagon (a seam: different vt), vt listed in
    an order unrelated to v's, more vt than v, one shared vn, relative indices, 3-component vt."""
    lines = ["# hand-written: a quad, a pentagon sharing its right edge, a triangle"]
    pts = [(2, 4), (14, 4), (14, 20), (2, 20), (28, 4), (30, 12), (28, 20)]
    lines += ["v %r %r %r" % world(c, r) for c, r in pts]
    lines.append("vn 0 0 -1")
    # the pentagon's vt first (3 components, w = 0), in reverse corner order: file order != index order
    for c, r in reversed(PENTAGON):
        u, v = uv_b(c, r)
        lines.append(f"vt {u!r} {1 - v!r} 0")
    for c, r in QUAD:
        u, v = uv_a(c, r)
        lines.append(f"vt {u!r} {1 - v!r}")
    lines.append("f 1/6/1 2/7/1 3/8/1 4/9/1")  # the quad (positive indices, v/vt/vn)
    # the pentagon: v 2, 5, 6, 7, 3 and vt 5..1, written relative (-1 = the latest vt, 9)
    lines.append("f -6/-5 -3/-6 -2/-7 \\\n  -1/-8 -5/-9")  # (a continued line, too)
    lines += ["v %r %r %r" % world(c, r) for c, r in TRIANGLE]
    lines.append("vt 0.25")
    lines.append("f -3/-1/1 -2/-1/1 -1/-1/1")
    return "\n".join(lines) + "\n"


def inside(poly, x, y):
    """Whether (x, y) lies inside the convex polygon (either winding)."""
    p = np.asarray(poly, float)
    e = np.roll(p, -1, 0) - p
    cross = e[:, 0] * (y - p[:, 1]) - e[:, 1] * (x - p[:, 0])
    return bool(np.all(cross > 0) or np.all(cross < 0))


def test_a_hand_written_obj_gives_the_uv_of_its_faces_at_every_pixel(tmp_path):
    path = tmp_path / "hand.obj"
    path.write_text(obj_text())
    mesh = mappings.load_mesh(path)
    assert mesh.n_triangles == 2 + 3 + 1  # quad and pentagon fanned
    assert len(mesh.positions) == 4 + 5 + 3  # the two shared positions split at the seam
    f = rasterize(mesh, pixel_camera(W, H))
    seen = {"a": 0, "b": 0, "c": 0}
    for r in range(H):
        for c in range(W):
            x, y = c + 0.5, r + 0.5
            region = "a" if inside(QUAD, x, y) else "b" if inside(PENTAGON, x, y) else "c" if inside(TRIANGLE, x, y) else None
            assert f.mask[r, c] == (region is not None), (c, r)
            if region is None:
                continue
            seen[region] += 1
            want = uv_a(x, y) if region == "a" else uv_b(x, y) if region == "b" else (0.25, 1.0)
            np.testing.assert_allclose(f.uv[r, c], want, atol=1e-9, err_msg=str((c, r, region)))
    assert seen["a"] == 12 * 16 and seen["b"] > 200 and seen["c"] > 10
    assert f.mask[12, 29]  # the pentagon's fifth corner region: a dropped pentagon would leave it empty


@pytest.mark.parametrize("text, line, match", [
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", 4, "index 0 is not valid"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", 4, "index 4 is out of range: 3 v defined"),
    ("v 0 0 0\nv 1 0 0\nf 1 2 -3\nv 0 1 0\n", 3, "index -3 is out of range: 2 v defined"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/2 3/1\n", 5, "vt index 2 is out of range"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1//1 2//1 3//1\n", 4, "vn index 1 is out of range: 0 vn"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", 4, "at least 3 corners"),
    ("v 0 0 0\nv 1 x 0\n", 2, "not numbers"),
    ("v 0 0 0\nv 1 nan 0\n", 2, "NaN or inf"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/a 2 3\n", 4, "is not a whole number"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1\nf 1 2 3\n", 6, "has no vt"),
])
def test_bad_obj_files_are_refused_naming_the_line(tmp_path, text, line, match):
    path = tmp_path / "bad.obj"
    path.write_text(text)
    with pytest.raises(GeometryError, match=match) as e:
        mappings.load_mesh(path)
    assert f"bad.obj:{line}:" in str(e.value)


def test_faces_without_vt_are_refused_when_nothing_else_gives_uv(tmp_path):
    path = tmp_path / "novt.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(GeometryError, match=r"novt.obj:4: .*no vt.*no proxy"):
        mappings.load_mesh(path, need_uv=True)
    m = mappings.load_mesh(path, need_uv=False)  # a proxy will assign them
    assert np.all(m.uv == 0) and m.n_triangles == 1
    (tmp_path / "none.obj").write_text("# only a comment\nv 0 0 0\n")
    with pytest.raises(GeometryError, match="has no faces"):
        mappings.load_mesh(tmp_path / "none.obj")


def test_a_bad_obj_in_a_scene_exits_2_with_one_line_naming_the_line(tmp_path, capsys):
    (tmp_path / "m.obj").write_text("v 0 0 1\nv 1 0 1\nv 0 1 1\nvt 0 0\nf 1/1 2/1 0/1\n")
    (tmp_path / "s.toml").write_text('[[objects]]\ntype = "file"\npath = "m.obj"\n')
    assert main(["render", str(tmp_path / "s.toml"), "-o", str(tmp_path / "f.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "m.obj:5:" in err and "index 0" in err, err
    assert not (tmp_path / "f.png").exists()
    (tmp_path / "e.toml").write_text('[[objects]]\ntype = "file"\npath = ""\n')
    assert main(["render", str(tmp_path / "e.toml"), "-o", str(tmp_path / "f.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert "is a folder" in err and "empty path" in err and "directory" not in err, err
