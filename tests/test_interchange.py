"""`aliasing export` and `aliasing score` (`aliasing.interchange`): the exported conventions
reproduce our projection and uv exactly, and a frame drawn by llvmpipe, written to EXR and
scored, has the metrics the gl: method has in a study (float32 EXR holds GL's float32 frame
exactly, so they agree to float64 rounding of the same sums: 1e-9 relative)."""

import base64
import json
import math

import meshio
import numpy as np
import pytest

from aliasing.cli import main
from aliasing.interchange import export_scene
from aliasing.render import render
from aliasing.scene import load_scene
from aliasing.study.cells import scenario_data
from aliasing.study.runner import run_study
from aliasing.study.spec import parse_study
from aliasing.texture import write_image
from peer_scenes import asymmetric_scene


def _toml(d: dict, prefix="") -> str:
    """A scene mapping as TOML (numbers, strings, lists of numbers, tables, arrays of tables)."""
    def val(v):
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(val(x) for x in v) + "]"
        return repr(float(v)) if isinstance(v, float) else str(v)

    keys = [f"{k} = {val(v)}" for k, v in d.items() if not isinstance(v, dict) and not (isinstance(v, list) and v and isinstance(v[0], dict))]
    out = ["\n".join(keys)]
    for k, v in d.items():
        if isinstance(v, dict):
            out.append(f"[{prefix}{k}]\n" + _toml(v, f"{prefix}{k}."))
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            out += [f"[[{prefix}{k}]]\n" + _toml(item, f"{prefix}{k}.") for item in v]
    return "\n".join(out) + "\n"


def test_the_exported_gltf_reproduces_our_projection(tmp_path):
    scene = asymmetric_scene()
    export_scene(scene, tmp_path)
    g = json.loads((tmp_path / "scene.gltf").read_text())
    blob = base64.b64decode(g["buffers"][0]["uri"].split(",", 1)[1])

    def accessor(i, dtype, n):
        a, v = g["accessors"][i], g["bufferViews"][g["accessors"][i]["bufferView"]]
        return np.frombuffer(blob, dtype, a["count"] * n, v["byteOffset"]).reshape(a["count"], n)

    prim = g["meshes"][0]["primitives"][0]
    pos = accessor(prim["attributes"]["POSITION"], np.float32, 3).astype(float)
    uv = accessor(prim["attributes"]["TEXCOORD_0"], np.float32, 2)
    np.testing.assert_allclose(uv, scene.objects[0].mesh.uv, atol=1e-7)  # glTF's uv origin is ours: no flip
    node = next(n for n in g["nodes"] if "camera" in n)
    m = np.array(node["matrix"]).reshape(4, 4).T  # column-major
    cam_space = (np.linalg.inv(m) @ np.c_[pos, np.ones(len(pos))].T).T[:, :3]  # glTF: camera looks down -z, x right, y up
    cam = scene.camera
    yfov = g["cameras"][0]["perspective"]["yfov"]
    h = (cam.height / 2) / math.tan(yfov / 2)
    col = cam.width / 2 + h * cam_space[:, 0] / -cam_space[:, 2]
    row = cam.height / 2 - h * cam_space[:, 1] / -cam_space[:, 2]
    np.testing.assert_allclose(np.c_[col, row], cam.project(cam.to_camera(pos)), atol=1e-4)  # float32 positions
    assert g["cameras"][0]["perspective"]["aspectRatio"] == pytest.approx(cam.width / cam.height)


def test_the_exported_obj_holds_vt_as_one_minus_v(tmp_path):
    scene = asymmetric_scene()
    export_scene(scene, tmp_path)
    mesh = meshio.read(tmp_path / "mesh.obj")
    src = scene.objects[0].mesh
    np.testing.assert_allclose(mesh.points, src.positions, rtol=1e-8)
    vt = mesh.point_data["obj:vt"]
    np.testing.assert_allclose(np.c_[vt[:, 0], 1 - vt[:, 1]], src.uv, atol=1e-8)
    conv = json.loads((tmp_path / "camera.json").read_text())
    assert {"handedness", "fov_axis", "pixels", "uv"} <= set(conv["conventions"]) and conv["fov_axis"] == "y"
    assert (tmp_path / "textures" / "t.exr").is_file() and (tmp_path / "textures" / "t.png").is_file()


@pytest.fixture(scope="module")
def gl_study(tmp_path_factory):
    out = tmp_path_factory.mktemp("glstudy")
    data = {"axes": {"distance": [4.0], "obliquity": [70.0], "texture_size": [64], "checks": [8], "resolution": [48]},
            "filters": [{"name": "gl:linear"}, {"name": "gl:trilinear"}],
            "metrics": {"compute": ["aliasing_error", "moire", "blur", "rmse", "psnr", "ssim"], "repeats": 1}}
    study = parse_study(data, name="gl")
    table = run_study(study, out, workers=1, progress=False)
    scene_path = out / "scene.toml"
    scene_path.write_text(_toml(scenario_data(study.scene, study.scenarios()[0])))
    return study, table, scene_path


@pytest.mark.parametrize("method", ["gl:linear", "gl:trilinear"])
def test_a_gl_frame_scored_from_exr_matches_the_study(gl_study, tmp_path, method, capsys):
    study, table, scene_path = gl_study
    scene = load_scene(scene_path)
    exr = write_image(tmp_path / "frame.exr", render(scene, filter_name=method).image)
    rc = main(["score", str(scene_path), str(exr), "--json", str(tmp_path / "s.json")])
    assert rc == 0, capsys.readouterr().err
    got = json.loads((tmp_path / "s.json").read_text())["metrics"]
    row = table[table["method"] == method].iloc[0]
    for m in study.metrics:
        assert got[m] == pytest.approx(float(row[m]), rel=1e-9, abs=1e-12, nan_ok=True), m


def test_score_names_a_mirrored_or_wrong_sized_frame(tmp_path, capsys):
    asym = asymmetric_scene(48, 32)  # (the study's floor is mirror-symmetric: a mirror would not show)
    p = tmp_path / "asym.toml"
    img = render(asym, filter_name="gl:linear").image
    export_scene(asym, tmp_path / "exp")
    # a scene file for the asymmetric scene: the exported OBJ and EXR texture
    p.write_text(f"""[camera]
position = {list(asym.camera.position)}
target = {list(asym.camera.target)}
up = {list(asym.camera.up)}
fov_y = {asym.camera.fov_y}
resolution = [48, 32]
near = {asym.camera.near}
far = {asym.camera.far}
[textures.t]
kind = "file"
path = "exp/textures/t.exr"
[[objects]]
type = "mesh"
texture = "t"
positions = {asym.objects[0].mesh.positions.tolist()}
uvs = {asym.objects[0].mesh.uv.tolist()}
triangles = {asym.objects[0].mesh.triangles.tolist()}
[render]
background = [0.18, 0.18, 0.18]
""")
    ok = write_image(tmp_path / "ok.exr", img)
    assert main(["score", str(p), str(ok)]) == 0, capsys.readouterr().err
    capsys.readouterr()
    bad = write_image(tmp_path / "mirrored.exr", img[:, ::-1])
    assert main(["score", str(p), str(bad)]) == 2
    err = capsys.readouterr().err
    assert "mirrored left-right" in err and len(err.strip().splitlines()) == 1, err
    small = write_image(tmp_path / "small.exr", img[:16])
    assert main(["score", str(p), str(small)]) == 2
    assert "48x16 but the scene's camera renders 48x32" in capsys.readouterr().err


def test_aliasing_check_takes_peer_names_with_a_colon(gl_study, capsys):
    """Results, cells and the regression check with method names holding a colon."""
    _, table, scene_path = gl_study
    out = scene_path.parent
    assert set(table["method"]) == {"gl:linear", "gl:trilinear"}
    assert main(["check", str(out), "--baseline", str(out / "results.csv")]) == 0, capsys.readouterr().err


def test_render_takes_a_peer_method_and_refuses_a_bad_one_in_one_line(tmp_path, capsys):
    from pathlib import Path

    scene = Path(__file__).resolve().parents[1] / "studies" / "oblique_plane.toml"
    out = tmp_path / "gl.exr"
    assert main(["render", str(scene), "--filter", "gl:aniso16", "-o", str(out)]) == 0 and out.is_file()
    assert "filter gl:aniso16" in capsys.readouterr().err
    assert main(["render", str(scene), "--filter", "gl:aniso1", "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "[2, 16]" in err, err
