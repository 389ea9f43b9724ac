"""Hostile and careless input to the files read and written (issue 36): export -> import is
exact, texture names never steer a write out of the -o folder, an output never replaces an input,
a failed export leaves nothing, empty meshes are left out, `score --json` is strict JSON, RGBA
PNGs are read unassociated, an EXR's data window is placed in its display window."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest

from aliasing.cli import main
from aliasing.errors import OutputError, SceneError, TextureError
from aliasing.geometry.mesh import Mesh
from aliasing.interchange import export_scene, texture_file_names
from aliasing.render import render
from aliasing.scene import Scene, SceneObject, load_scene, parse_scene
from aliasing.texture import read_image, read_texture, write_image
from aliasing.texture.colour_space import decode
from peer_scenes import asymmetric_scene


def run_cli(argv, capsys):
    rc = main([str(a) for a in argv])
    return rc, capsys.readouterr().err


def files_under(root: Path) -> set:
    return {p for p in root.rglob("*") if p.is_file()}


def scene_toml(asym, obj_path: str, tex_path: str) -> str:
    """The asymmetric scene as a scene file reading the exported mesh and texture back."""
    cam = asym.camera
    return (f"[camera]\nposition = {list(cam.position)}\ntarget = {list(cam.target)}\nup = {list(cam.up)}\n"
            f"fov_y = {cam.fov_y}\nresolution = [{cam.width}, {cam.height}]\nnear = {cam.near}\nfar = {cam.far}\n"
            f'[textures.t]\nkind = "file"\npath = "{tex_path}"\n'
            f'[[objects]]\ntype = "file"\ntexture = "t"\npath = "{obj_path}"\n'
            f"[render]\nbackground = [0.18, 0.18, 0.18]\n")


def test_export_then_import_gives_the_same_mesh_and_frame(tmp_path):
    """The exported OBJ read back with type = "file" has our uv (OBJ's 1 - v undone), on a mesh
    whose uv has no symmetry in v (v in [0, 1.5]): a flip would give v in [-0.5, 1]."""
    asym = asymmetric_scene(48, 32)
    export_scene(asym, tmp_path / "exp")
    (tmp_path / "back.toml").write_text(scene_toml(asym, "exp/mesh.obj", "exp/textures/t.exr"))
    back = load_scene(tmp_path / "back.toml")
    src, got = asym.objects[0].mesh, back.objects[0].mesh
    np.testing.assert_array_equal(got.triangles, src.triangles)
    np.testing.assert_allclose(got.positions, src.positions, rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(got.uv, src.uv, atol=1e-7)  # float32 rounding (vt written with 9 digits)
    assert src.uv[:, 1].max() == pytest.approx(1.5)
    np.testing.assert_array_equal(back.textures["t"].linear, asym.textures["t"].linear)
    a, b = render(asym), render(back)
    np.testing.assert_array_equal(a.mask, b.mask)
    np.testing.assert_allclose(b.image, a.image, atol=1e-5)


HOSTILE_NAMES = ["../../../escaped", "/abs", "a/b", "", "n\0ul", "x" * 300, "T", "t", "con", "my tex.v2"]


def test_texture_names_never_write_outside_the_output_folder(tmp_path, capsys):
    names = HOSTILE_NAMES
    scene = parse_scene({"camera": {"resolution": [16, 16]}, "textures": {n: {"size": 8, "checks": 2} for n in names},
                         "objects": [{"type": "checker_plane", "texture": n} for n in names]}, base=tmp_path)
    work = tmp_path / "a" / "b" / "c"
    work.mkdir(parents=True)
    before = files_under(tmp_path)
    out = work / "out"
    written = export_scene(scene, out)
    new = files_under(tmp_path) - before
    assert new == set(written) and all(out in p.parents for p in new)
    assert not Path("/abs.png").exists() and not Path("/abs.exr").exists()
    stems = texture_file_names(names)
    assert len(set(s.lower() for s in stems.values())) == len(names)  # distinct, ignoring case
    assert all(len(s) <= 64 and s and s[0] != "." and "/" not in s and "\0" not in s for s in stems.values())
    assert stems["T"] == "T" and stems["t"] == "t-2" and ".." not in stems["../../../escaped"]
    cam = json.loads((out / "camera.json").read_text())
    assert set(cam["textures"]) == set(names)
    for n in names:
        assert (out / cam["textures"][n]["png"]).is_file() and (out / cam["textures"][n]["exr"]).is_file()
    g = json.loads((out / "scene.gltf").read_text())
    assert all((out / im["uri"]).is_file() for im in g["images"])
    mtl = (out / "mesh.mtl").read_text()
    assert all(f"map_Kd textures/{s}.png" in mtl for s in stems.values())
    # through the CLI: a scene whose only texture is named "../../x", with -o in a folder of its own
    (tmp_path / "s.toml").write_text('[textures."../../x"]\nsize = 8\n[[objects]]\ntype = "checker_plane"\ntexture = "../../x"\n')
    before = files_under(tmp_path)
    rc, err = run_cli(["export", tmp_path / "s.toml", "-o", work / "cli"], capsys)
    assert rc == 0, err
    assert all(work / "cli" in p.parents for p in files_under(tmp_path) - before)


def test_an_export_that_fails_leaves_nothing(tmp_path, monkeypatch):
    import aliasing.texture as texture_pkg

    scene = asymmetric_scene(16, 16)
    calls = []

    def failing(path, linear):
        calls.append(path)
        if len(calls) == 2:
            raise OutputError("disk full (simulated)")
        return write_image(path, linear)

    monkeypatch.setattr(texture_pkg, "write_image", failing)
    with pytest.raises(OutputError, match="simulated"):
        export_scene(scene, tmp_path / "new")
    assert not (tmp_path / "new").exists() and list(tmp_path.iterdir()) == []
    old = tmp_path / "old"
    old.mkdir()
    (old / "mine.txt").write_text("keep")
    calls.clear()
    with pytest.raises(OutputError, match="simulated"):
        export_scene(scene, old)
    assert sorted(p.name for p in old.iterdir()) == ["mine.txt"]  # no textures/, no temporary folder
    monkeypatch.undo()
    export_scene(scene, old)  # into an existing folder: its own files kept, the export's added
    assert {p.name for p in old.iterdir()} == {"mine.txt", "textures", "mesh.obj", "mesh.mtl", "scene.gltf", "camera.json"}


def test_an_output_that_would_replace_an_input_is_refused(tmp_path, capsys):
    asym = asymmetric_scene(48, 32)
    export_scene(asym, tmp_path)  # tmp_path/mesh.obj and textures/t.exr: the inputs of the scene below
    (tmp_path / "s.toml").write_text(scene_toml(asym, "mesh.obj", "textures/t.exr"))
    mesh_before = (tmp_path / "mesh.obj").read_bytes()
    rc, err = run_cli(["export", tmp_path / "s.toml", "-o", tmp_path], capsys)
    assert rc == 2 and "would replace the input" in err and len(err.strip().splitlines()) == 1, err
    assert (tmp_path / "mesh.obj").read_bytes() == mesh_before
    frame = write_image(tmp_path / "frame.exr", render(asym, filter_name="bilinear").image)
    frame_before = frame.read_bytes()
    for target in (frame, tmp_path / "s.toml", tmp_path / "textures" / "t.exr"):
        rc, err = run_cli(["score", tmp_path / "s.toml", frame, "--json", target], capsys)
        assert rc == 2 and "--json" in err and "input" in err and len(err.strip().splitlines()) == 1, err
    assert frame.read_bytes() == frame_before


def test_score_json_is_strict_json_with_null_for_undefined_metrics(tmp_path, capsys, monkeypatch):
    import aliasing.interchange as interchange
    from types import SimpleNamespace

    def refuse(c):
        raise ValueError(f"not JSON: {c}")

    asym = asymmetric_scene(48, 32)
    export_scene(asym, tmp_path / "exp")
    (tmp_path / "s.toml").write_text(scene_toml(asym, "exp/mesh.obj", "exp/textures/t.exr"))
    scene = load_scene(tmp_path / "s.toml")
    frame = write_image(tmp_path / "ref.exr", render(scene, filter_name="reference").image)
    rc, err = run_cli(["score", tmp_path / "s.toml", frame, "--json", tmp_path / "s.json"], capsys)
    assert rc == 0, err
    got = json.loads((tmp_path / "s.json").read_text(), parse_constant=refuse)
    undefined = [k for k, v in got["metrics"].items() if v is None]
    assert all(isinstance(v, float) for v in got["metrics"].values() if v is not None)
    assert all(k in got["notes"] for k in undefined), got["notes"]
    # an infinite value (the PSNR of a frame equal to the reference) is null too, with a note
    fake = SimpleNamespace(metrics={"rmse": 0.0, "psnr": float("inf"), "blur": float("nan")}, notes={"blur": "no blurred pixel"},
                           pixels={"pixels": 1}, alignment=SimpleNamespace(message="ok", verdict="aligned"))
    monkeypatch.setattr(interchange, "score_frame", lambda *a, **k: fake)
    rc, err = run_cli(["score", tmp_path / "s.toml", frame, "--json", tmp_path / "inf.json"], capsys)
    assert rc == 0, err
    got = json.loads((tmp_path / "inf.json").read_text(), parse_constant=refuse)
    assert got["metrics"] == {"rmse": 0.0, "psnr": None, "blur": None}
    assert "inf" in got["notes"]["psnr"] and got["notes"]["blur"] == "no blurred pixel"


def _write_rgba_png(path, pixels):
    """An 8-bit RGBA PNG holding ``pixels`` exactly (unassociated, as PNG stores colour)."""
    spec = oiio.ImageSpec(pixels.shape[1], pixels.shape[0], pixels.shape[2], oiio.UINT8)
    spec.attribute("oiio:UnassociatedAlpha", 1)
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), spec) and out.write_image(pixels)
    out.close()


def test_an_rgba_png_is_read_unassociated_and_its_alpha_dropped_from_the_texture(tmp_path):
    px = np.array([[[255, 255, 255, 128], [100, 150, 200, 64]], [[0, 0, 0, 0], [255, 0, 10, 255]]], np.uint8)
    p = tmp_path / "rgba.png"
    _write_rgba_png(p, px)
    arr, enc = read_image(p)
    assert enc == "srgb" and arr.shape == (2, 2, 4)
    np.testing.assert_allclose(arr, px / 255.0, atol=1e-7)  # colour as stored, alpha kept
    tex = read_texture(p)
    assert tex.channels == 3
    np.testing.assert_allclose(tex.linear, decode(px[:, :, :3] / 255.0, "srgb"), atol=1e-6)
    assert tex.linear[0, 0, 0] == pytest.approx(1.0)  # white at alpha 0.5: 1.0, not 0.216
    # grey + alpha: one channel, not grey / alpha / grey
    spec = oiio.ImageSpec(2, 1, 2, oiio.UINT8)
    spec.attribute("oiio:UnassociatedAlpha", 1)
    out = oiio.ImageOutput.create(str(tmp_path / "ga.png"))
    assert out.open(str(tmp_path / "ga.png"), spec) and out.write_image(np.array([[[200, 50], [30, 255]]], np.uint8))
    out.close()
    ga = read_texture(tmp_path / "ga.png")
    assert ga.channels == 1
    np.testing.assert_allclose(ga.data[0, :, 0], [200 / 255, 30 / 255], atol=1e-7)
    # our own writer: alpha stored as given (not sRGB-encoded), colour not divided by alpha
    lin = np.array([[[0.2, 0.5, 0.8, 0.5], [1.0, 0.0, 0.3, 0.25]]])
    back, _ = read_image(write_image(tmp_path / "w.png", lin))
    np.testing.assert_allclose(back[:, :, 3], lin[:, :, 3], atol=0.5 / 255 + 1e-7)
    np.testing.assert_allclose(decode(back[:, :, :3].astype(float), "srgb"), lin[:, :, :3], atol=3e-3)


def test_an_exr_data_window_is_placed_in_its_display_window(tmp_path):
    spec = oiio.ImageSpec(3, 2, 3, oiio.FLOAT)
    spec.x, spec.y = 1, 2
    spec.full_x, spec.full_y, spec.full_width, spec.full_height = 0, 0, 6, 5
    p = tmp_path / "dw.exr"
    data = np.arange(18, dtype=np.float32).reshape(2, 3, 3) + 1
    out = oiio.ImageOutput.create(str(p))
    assert out.open(str(p), spec) and out.write_image(data)
    out.close()
    with pytest.warns(UserWarning, match="data window .* read as 0"):
        arr, enc = read_image(p)
    assert enc == "linear" and arr.shape == (5, 6, 3)
    want = np.zeros((5, 6, 3), np.float32)
    want[2:4, 1:4] = data
    np.testing.assert_array_equal(arr, want)


def test_empty_paths_and_empty_meshes(tmp_path, capsys):
    with pytest.raises(SceneError, match="is a folder.*empty path"):
        parse_scene({"textures": {"t": {"kind": "file", "path": ""}}, "objects": [{"type": "checker_plane", "texture": "t"}]},
                    base=tmp_path)
    with pytest.raises(TextureError, match="is a folder"):
        read_texture(tmp_path)
    good = asymmetric_scene(16, 16)
    empty = SceneObject(Mesh(np.zeros((3, 3)), np.zeros((3, 2)), np.zeros((0, 3), int)), "t", {"type": "mesh"})
    scene = Scene(good.camera, good.textures, [empty, good.objects[0]], good.render)
    export_scene(scene, tmp_path / "out")
    g = json.loads((tmp_path / "out" / "scene.gltf").read_text())
    assert len(g["meshes"]) == 1 and all(a["count"] > 0 for a in g["accessors"])
    assert [n["mesh"] for n in g["nodes"] if "mesh" in n] == [0]
    assert "objects[0]" in json.loads((tmp_path / "out" / "camera.json").read_text())["left_out"]
    with pytest.raises(OutputError, match="no object has triangles"):
        export_scene(Scene(good.camera, good.textures, [empty], good.render), tmp_path / "none")
    assert not (tmp_path / "none").exists()
    (tmp_path / "e.toml").write_text('[[objects]]\ntype = "mesh"\npositions = [[0, 0, 1], [1, 0, 1], [0, 1, 1]]\n'
                                     'uvs = [[0, 0], [1, 0], [0, 1]]\ntriangles = []\n[[objects]]\ntype = "checker_plane"\n')
    rc, err = run_cli(["export", tmp_path / "e.toml", "-o", tmp_path / "cli"], capsys)
    assert rc == 0 and "objects[0] has no triangles and is left out" in err, err
    assert os.path.isfile(tmp_path / "cli" / "scene.gltf")
