"""Fuzzing the OBJ reader (issue 36, item 6): hypothesis writes OBJ files from a small grammar
(v, vt with 1 to 3 components, vn, faces of 3 to 6 corners in every index form, positive and
relative indices, sometimes invalid ones, comments, blank lines, continuations) and checks
`load_mesh` against an oracle that reads the generated *structure*, never the text: either the
mesh's triangles carry exactly the referenced positions and (u, 1 - v) at every corner, or one
AliasingError line naming the file (and the line, where a line is at fault)."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from aliasing.errors import AliasingError
from aliasing.geometry.mappings import load_mesh

FAST = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow])

coord = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False, width=64)
NOT_NUMBERS = ["a", "1.5", "one", "0x1", "1e2", "+-1", "--2"]


@st.composite
def index_ref(draw, count: int, clean: bool = False):
    """(token, 0-based index or None when the token is invalid) for a reference to one of
    ``count`` statements defined so far; mostly valid, sometimes 0, out of range or not a number
    (never, where ``clean`` and ``count``)."""
    kind = draw(st.integers(0, 16 if clean and count else 19))
    if count and kind < 9:
        k = draw(st.integers(1, count))
        return str(k), k - 1
    if count and kind < 17:
        k = draw(st.integers(1, count))
        return str(-k), count - k
    bad = draw(st.integers(0, 3))
    if bad == 0:
        return "0", None
    if bad == 1:
        return str(count + draw(st.integers(1, 5))), None
    if bad == 2:
        return str(-(count + draw(st.integers(1, 5)))), None
    return draw(st.sampled_from(NOT_NUMBERS)), None


@st.composite
def obj_files(draw):
    """(lines of the file, the structure the oracle reads). Each statement of the structure is
    a dict: its (start) line, its kind, and for faces per corner (v index, vt index or -1, ok)."""
    forms_allowed = draw(st.sampled_from([("v/vt", "v/vt/vn"), ("v", "v//vn"), ("v", "v/vt", "v//vn", "v/vt/vn")]))
    clean = draw(st.booleans())  # half the files: a preamble of v, vt, vn and no invalid token
    n_v = n_vt = n_vn = 0
    pos, tex = [], []
    lines, stmts = [], []
    preamble = ["v"] * draw(st.integers(3, 6)) + ["vt"] * draw(st.integers(1, 4)) + ["vn"] * draw(st.integers(1, 2)) if clean else []
    for what in preamble + [None] * draw(st.integers(1, 14)):
        if what is None:
            what = draw(st.sampled_from(["v", "v", "v", "vt", "vt", "vn", "f", "f", "f", "#", "blank"] + ([] if clean else ["bad_number"])))
        line_no = len(lines) + 1
        comment = draw(st.sampled_from(["", "", " # trailing", "\t# a # b"]))
        if what == "v":
            xyz = draw(st.tuples(coord, coord, coord))
            extra = draw(st.sampled_from(["", "", " 1.0", " 0.5 0.2 0.1"]))  # a weight or a vertex colour
            lines.append(f"v {xyz[0]!r} {xyz[1]!r}  {xyz[2]!r}{extra}{comment}")
            pos.append(xyz)
            n_v += 1
            stmts.append(dict(kind="v", line=line_no, ok=True))
        elif what == "vt":
            comps = draw(st.lists(coord, min_size=1, max_size=3))
            lines.append("vt " + " ".join(repr(c) for c in comps) + comment)
            tex.append((comps[0], comps[1] if len(comps) > 1 else 0.0))
            n_vt += 1
            stmts.append(dict(kind="vt", line=line_no, ok=True))
        elif what == "vn":
            xyz = draw(st.tuples(coord, coord, coord))
            lines.append(f"vn {xyz[0]!r} {xyz[1]!r} {xyz[2]!r}{comment}")
            n_vn += 1
            stmts.append(dict(kind="vn", line=line_no, ok=True))
        elif what == "#":
            lines.append(draw(st.sampled_from(["# a comment", "#", "  # f 1 2 3", "#v 1 2 3"])))
        elif what == "blank":
            lines.append(draw(st.sampled_from(["", "   ", "\t"])))
        elif what == "bad_number":
            lines.append(draw(st.sampled_from(["v 1 nan 2", "v 1 2", "vt 1 2 3 4", "vt x", "vn 1 inf 0", "v 1 2 three", "vt"])))
            stmts.append(dict(kind="bad", line=line_no, ok=False))
        else:
            corners, tokens, ok = [], [], True
            for _ in range(draw(st.integers(3, 6))):
                form = draw(st.sampled_from(forms_allowed + (("v/vt/vn/x",) if not clean and draw(st.integers(0, 30)) == 0 else ())))
                tv, iv = draw(index_ref(n_v, clean))
                it = -1
                if form == "v":
                    tok = tv
                elif form == "v/vt":
                    tt, it = draw(index_ref(n_vt, clean))
                    tok = f"{tv}/{tt}"
                elif form == "v//vn":
                    tn, inn = draw(index_ref(n_vn, clean))
                    ok &= inn is not None
                    tok = f"{tv}//{tn}"
                elif form == "v/vt/vn":
                    tt, it = draw(index_ref(n_vt, clean))
                    tn, inn = draw(index_ref(n_vn, clean))
                    ok &= inn is not None
                    tok = f"{tv}/{tt}/{tn}"
                else:
                    tok, ok = f"{tv}/1/1/1", False
                ok &= iv is not None and it is not None
                corners.append((iv, -1 if it is None else it))
                tokens.append(tok)
            text = "f " + " ".join(tokens)
            if len(tokens) > 3 and draw(st.integers(0, 4)) == 0:  # a continued line: its statement's line is the first
                lines.append("f " + " ".join(tokens[:2]) + " \\")
                text = "  " + " ".join(tokens[2:])
            lines.append(text + comment)
            stmts.append(dict(kind="f", line=line_no, ok=ok, corners=corners))
    return lines, dict(stmts=stmts, pos=pos, tex=tex)


def oracle(structure):
    """("error", line or None) or ("mesh", corner positions (T, 3, 3), corner uv (T, 3, 2)),
    read from the generated structure by the rules of `aliasing.geometry.obj`'s docstring."""
    faces = []
    for s in structure["stmts"]:
        if not s["ok"]:
            return "error", s["line"]
        if s["kind"] == "f":
            faces.append(s)
    if not faces:
        return "error", None  # no faces: the message names the file
    with_vt = [f for f in faces if any(it >= 0 for _, it in f["corners"])]
    without = [f["line"] for f in faces if any(it < 0 for _, it in f["corners"])]
    if with_vt and without:
        return "error", min(without)  # corners with and without vt (need_uv=None)
    P, UV = [], []
    for f in faces:
        c = f["corners"]
        for i in range(1, len(c) - 1):
            tri = (c[0], c[i], c[i + 1])
            P.append([structure["pos"][iv] for iv, _ in tri])
            UV.append([(structure["tex"][it][0], 1.0 - structure["tex"][it][1]) if it >= 0 else (0.0, 0.0) for _, it in tri])
    return "mesh", np.array(P, dtype=np.float64).reshape(-1, 3, 3), np.array(UV, dtype=np.float64).reshape(-1, 3, 2)


@settings(max_examples=300, **FAST)
@given(obj=obj_files(), newline=st.sampled_from(["\n", "\r\n"]))
def test_any_obj_gives_its_exact_corners_or_one_line_naming_file_and_line(obj, newline):
    lines, structure = obj
    expected = oracle(structure)
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "fuzz.obj"
        path.write_bytes((newline.join(lines) + newline).encode())
        try:
            mesh = load_mesh(path)
        except AliasingError as e:
            msg = str(e)
            assert expected[0] == "error", f"refused a valid file: {msg}\n" + "\n".join(lines)
            assert "\n" not in msg and "\r" not in msg, msg
            assert str(path) in msg, msg
            if expected[1] is not None:
                assert f"{path}:{expected[1]}:" in msg, (expected, msg)
            return
    assert expected[0] == "mesh", f"accepted a file the rules refuse at line {expected[1]}:\n" + "\n".join(lines)
    _, P, UV = expected
    assert mesh.n_triangles == sum(len(s["corners"]) - 2 for s in structure["stmts"] if s["kind"] == "f") == len(P)
    corner_p, corner_uv = mesh.corners()
    np.testing.assert_array_equal(corner_p, P)
    np.testing.assert_array_equal(corner_uv, UV)


def test_the_grammar_reaches_both_outcomes_and_every_form():
    """The strategy is not degenerate: among a fixed sample, valid meshes, line errors, file
    errors, polygons of 3..6 corners, 1- to 3-component vt and relative indices all occur."""
    seen, outcomes = set(), []

    @settings(max_examples=300, **FAST)
    @given(obj=obj_files())
    def collect(obj):
        lines, structure = obj
        out = oracle(structure)
        outcomes.append(out[0] if out[0] == "mesh" else ("line" if out[1] else "file"))
        seen.add(outcomes[-1])
        for s in structure["stmts"]:
            if s["kind"] == "f":
                seen.add(len(s["corners"]))
        for ln in lines:
            tok = ln.split()
            if tok[:1] == ["vt"]:
                seen.add(f"vt{len(tok) - 1 - tok.count('#')}" if "#" not in ln else "vt#")
            if tok[:1] == ["f"] and any(t.startswith("-") for t in tok[1:]):
                seen.add("relative")
    collect()
    assert {"mesh", "line", "file", 3, 4, 5, 6, "vt1", "vt2", "vt3", "relative"} <= seen, seen
    assert outcomes.count("mesh") >= len(outcomes) // 5, {k: outcomes.count(k) for k in set(outcomes)}
