"""Frames made elsewhere: a scene written for any renderer (`export_scene`), and a frame from any
renderer scored against the ground truth (`score_frame`), after a check that it lines up.

`export_scene` writes into one folder:

- ``scene.gltf``: every object as a glTF 2.0 mesh (world positions, our uv as TEXCOORD_0: glTF's
  uv origin is the image's top-left corner, like ours, so no flip), its texture as the material's
  baseColorTexture (the PNG), the wrap mode as the sampler's, and the camera as a perspective (or
  orthographic) camera node;
- ``mesh.obj`` + ``mesh.mtl``: the same meshes as Wavefront OBJ, with ``vt u (1 - v)``: OBJ and
  the renderers that read it put vt's v = 0 at the image's *bottom* row, ours is the top;
- ``textures/NAME.exr`` (linear light, float32) and ``textures/NAME.png`` (sRGB-encoded, 8-bit),
  NAME the texture's name made safe as a file name (`texture_file_names`);
- ``camera.json``: the camera with every convention spelled out (handedness, axes, fov axis,
  pixel centres, v direction, depth range), its matrices, and what frame to send back.

Reading ``mesh.obj`` back (``type = "file"``, `aliasing.geometry.obj`) undoes the ``1 - v``: the
round trip gives the same uv to float32 rounding. The export writes all its files or none.

`score_frame` takes a frame (an EXR of linear light, or any image OpenImageIO reads: an sRGB
PNG is decoded), checks its size and alignment against our own bilinear frame of the scene
(`aliasing.alignment`: mirrored, upside down, v-flipped, shifted, sRGB-encoded, wrong size are
named), then computes every single-frame metric of the registry against the exact reference.
An alpha channel, if present, is the frame's coverage.
"""

from __future__ import annotations

import base64
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from aliasing.atomic import write_atomic
from aliasing.errors import AliasingError, OutputError
from aliasing.filters import PLAIN_FILTER

__all__ = ["export_scene", "score_frame", "Score", "camera_conventions", "texture_file_names", "scene_inputs", "same_file",
           "empty_objects"]

_GL_WRAP = {"repeat": 10497, "clamp": 33071, "mirror": 33648, "border": 33071}


def camera_conventions(cam) -> dict:
    """The camera as data, with every convention a renderer must match spelled out."""
    world_to_camera = np.eye(4)
    world_to_camera[:3, :3] = np.stack([cam.right, cam.true_up, cam.forward])
    world_to_camera[:3, 3] = -world_to_camera[:3, :3] @ np.asarray(cam.position, float)
    d = {
        "projection": cam.projection,
        "position": list(map(float, cam.position)), "target": list(map(float, cam.target)), "up": list(map(float, cam.up)),
        "right": cam.right.tolist(), "true_up": cam.true_up.tolist(), "forward": cam.forward.tolist(),
        "width": cam.width, "height": cam.height, "near": cam.near, "far": cam.far,
        "conventions": {
            "handedness": "right-handed world; the camera looks along forward = normalize(target - position), with "
                          "right = forward x up (normalized) and true_up = right x forward: image x grows along right, image y "
                          "(upwards) along true_up. Looking down world +z with up +y, right is world -x.",
            "camera_space": "x = right, y = true_up, z = forward (z > 0 in front); world_to_camera below maps world points there",
            "fov_axis": "vertical: fov_y spans the image height; the horizontal fov follows from the aspect W/H (fov_x below)",
            "pixels": "pixel (c, r), column c from the left, row r from the TOP, covers [c, c+1) x [r, r+1); its centre is "
                      "(c + 0.5, r + 0.5), where the frame's value is taken (or the pixel's area average)",
            "projection": "x' = h x / z, y' = h y / z with h = (H/2) / tan(fov_y/2) pixels (focal_px); c = W/2 + x', r = H/2 - y'"
                          if cam.is_perspective else
                          "x' = s x, y' = s y with s = H / ortho_height pixels per world unit; c = W/2 + x', r = H/2 - y'",
            "uv": "u runs along texture columns (left to right), v along rows from the TOP: (u, v) = (0, 0) is the top-left "
                  "corner of texture row 0; texel (i, j) has its centre at ((i + 0.5)/W, (j + 0.5)/H). glTF uses the same "
                  "origin; mesh.obj stores vt = (u, 1 - v) for OBJ's bottom-up habit",
            "colour": "textures and frames are linear light (Rec. 709 primaries); textures/*.exr hold linear values, "
                      "textures/*.png the sRGB encoding (IEC 61966-2-1). Filter in linear light.",
            "depth": "z' = n + f - f n / z (n at the near plane, f at the far plane); nearer wins",
            "frame_to_return": f"an EXR of {cam.width}x{cam.height} linear-light RGB (float), row 0 at the top; an alpha "
                               "channel, if written, is read as coverage. Score it with `aliasing score SCENE.toml FRAME.exr`.",
        },
        "world_to_camera": world_to_camera.tolist(),
    }
    if cam.is_perspective:
        d.update(fov_y_deg=cam.fov_y, fov_x_deg=math.degrees(2 * math.atan(math.tan(math.radians(cam.fov_y) / 2) * cam.width / cam.height)),
                 fov_axis="y", focal_px=cam.focal_px)
    else:
        d.update(ortho_height=cam.ortho_height, ortho_width=cam.ortho_height * cam.width / cam.height)
    return d


def _gltf(scene, objects, stems) -> dict:
    """glTF 2.0 of ``objects`` ((index, object) pairs, each with triangles: the schema forbids an
    accessor of count 0), their textures by ``stems`` (name -> file name stem)."""
    cam = scene.camera
    blobs, views, accessors, meshes, nodes = [], [], [], [], []
    offset = 0

    def add(arr, target, kind, ctype=5126):
        nonlocal offset
        data = np.ascontiguousarray(arr).tobytes()
        views.append({"buffer": 0, "byteOffset": offset, "byteLength": len(data), "target": target})
        acc = {"bufferView": len(views) - 1, "componentType": ctype, "count": int(arr.shape[0]), "type": kind}
        if kind == "VEC3":
            acc.update(min=arr.min(0).tolist(), max=arr.max(0).tolist())
        accessors.append(acc)
        blobs.append(data + b"\0" * (-len(data) % 4))
        offset += len(data) + (-len(data) % 4)
        return len(accessors) - 1

    names = list(stems)
    for k, obj in objects:
        m = obj.mesh
        ip = add(m.positions.astype(np.float32), 34962, "VEC3")
        it = add(m.uv.astype(np.float32), 34962, "VEC2")
        ii = add(m.triangles.astype(np.uint32).ravel(), 34963, "SCALAR", 5125)
        meshes.append({"name": f"object{k}", "primitives": [{"attributes": {"POSITION": ip, "TEXCOORD_0": it}, "indices": ii,
                                                            "material": names.index(obj.texture)}]})
        nodes.append({"name": f"object{k}", "mesh": len(meshes) - 1})
    basis = np.eye(4)
    basis[:3, 0], basis[:3, 1], basis[:3, 2], basis[:3, 3] = cam.right, cam.true_up, -cam.forward, cam.position
    camera = ({"type": "perspective", "perspective": {"yfov": math.radians(cam.fov_y), "aspectRatio": cam.width / cam.height,
                                                       "znear": cam.near, "zfar": cam.far}} if cam.is_perspective else
              {"type": "orthographic", "orthographic": {"xmag": cam.ortho_height * cam.width / cam.height / 2, "ymag": cam.ortho_height / 2,
                                                         "znear": cam.near, "zfar": cam.far}})
    nodes.append({"name": "camera", "camera": 0, "matrix": basis.T.ravel().tolist()})  # glTF matrices are column-major
    blob = b"".join(blobs)
    textures = [scene.textures[n] for n in names]
    return {"asset": {"version": "2.0", "generator": "aliasing export"},
            "scene": 0, "scenes": [{"nodes": list(range(len(nodes)))}], "nodes": nodes, "meshes": meshes, "cameras": [camera],
            "buffers": [{"byteLength": len(blob), "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}],
            "bufferViews": views, "accessors": accessors,
            "images": [{"uri": f"textures/{stems[n]}.png"} for n in names],
            "samplers": [{"magFilter": 9729, "minFilter": 9987, "wrapS": _GL_WRAP[t.wrap], "wrapT": _GL_WRAP[t.wrap]} for t in textures],
            "textures": [{"source": i, "sampler": i} for i in range(len(names))],
            "materials": [{"name": n, "pbrMetallicRoughness": {"baseColorTexture": {"index": i}, "metallicFactor": 0.0, "roughnessFactor": 1.0},
                           "extensions": {"KHR_materials_unlit": {}}} for i, n in enumerate(names)],
            "extensionsUsed": ["KHR_materials_unlit"],
            "extras": {"conventions": "see camera.json; the frame's value is the texture itself (an unlit surface)"}}


def _obj(objects, stems) -> tuple[str, str]:
    """mesh.obj and mesh.mtl of ``objects`` ((index, object) pairs), materials named by ``stems``."""
    lines = ["# aliasing export: world positions; vt = (u, 1 - v) (OBJ's v = 0 is the image's bottom row); see camera.json",
             "mtllib mesh.mtl"]
    base = 1
    for k, obj in objects:
        m = obj.mesh
        lines.append(f"o object{k}")
        lines += [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in m.positions]
        lines += [f"vt {u:.9g} {1.0 - v:.9g}" for u, v in m.uv]
        lines.append(f"usemtl {stems[obj.texture]}")
        lines += [f"f {a + base}/{a + base} {b + base}/{b + base} {c + base}/{c + base}" for a, b, c in m.triangles]
        base += len(m.positions)
    mtl = [f"newmtl {n}\nKd 1 1 1\nKe 1 1 1\nmap_Kd textures/{n}.png\nmap_Ke textures/{n}.png" for n in stems.values()]
    return "\n".join(lines) + "\n", "\n\n".join(mtl) + "\n"


_RESERVED = {"con", "prn", "aux", "nul", *(f"com{i}" for i in range(1, 10)), *(f"lpt{i}" for i in range(1, 10))}
_MAX_STEM = 64


def texture_file_names(names) -> dict:
    """Texture name -> a file name stem safe in any folder: letters, digits, ``_`` and ``-`` kept,
    every other character (``/``, ``..``, NUL, spaces, dots) ``_``; empty -> ``texture``; at most
    64 characters (a longer one ends in a digest of the name); names that would collide (ignoring
    case, as some file systems do) or are device names on Windows get a suffix. A name already
    safe is its own stem. Why: a texture's name is a scene's key, not a path, and must never
    steer a write out of the export's folder (``../../x``, ``/abs``)."""
    import hashlib
    import re

    out, used = {}, set()
    for name in names:
        stem = re.sub(r"[^A-Za-z0-9_-]", "_", name) or "texture"
        if len(stem) > _MAX_STEM:
            stem = stem[:_MAX_STEM - 9] + "-" + hashlib.sha1(name.encode("utf-8", "surrogatepass")).hexdigest()[:8]
        if stem.lower() in _RESERVED:
            stem += "_"
        base, k = stem, 2
        while stem.lower() in used:
            stem, k = f"{base}-{k}", k + 1
        used.add(stem.lower())
        out[name] = stem
    return out


def scene_inputs(scene_path) -> list[Path]:
    """The files a scene file reads: itself, its file textures' and mesh files' paths (resolved
    as the parser does), so that no output overwrites one. Unreadable scene text: itself only."""
    import tomllib

    p = Path(scene_path)
    found = [p]
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return found
    tables = [data.get("texture")] + list((data.get("textures") or {}).values() if isinstance(data.get("textures"), dict) else [])
    objs = data.get("objects") if isinstance(data.get("objects"), list) else []
    for t in tables + objs:
        if isinstance(t, dict) and isinstance(t.get("path"), str) and t["path"]:
            q = Path(t["path"])
            found.append(q if q.is_absolute() else p.parent / q)
    return found


def same_file(a, b) -> bool:
    """Whether paths ``a`` and ``b`` name one file (resolved; hard links too, where both exist)."""
    a, b = Path(a), Path(b)
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
        return a.resolve() == b.resolve()
    except (OSError, ValueError):
        return False


def empty_objects(scene) -> list[int]:
    """Indices of the objects without triangles, which `export_scene` leaves out."""
    return [k for k, o in enumerate(scene.objects) if o.mesh.n_triangles == 0]


def export_scene(scene, out_dir, *, inputs=None) -> list[Path]:
    """Write ``scene`` for another renderer into ``out_dir`` (created); returns the files written.

    All or nothing: the files are made in a temporary folder (beside ``out_dir``, or inside it
    when it exists) and moved into place only once all are written, so a failure leaves
    ``out_dir`` as it was. Every file lies inside ``out_dir``: textures are named by
    `texture_file_names` (camera.json maps each texture's name to its files), and a ``textures``
    symlink leading elsewhere is refused. An output that would replace one of ``inputs`` (by
    default `scene_inputs` of the scene's file) is refused. Objects without triangles are left
    out (glTF forbids empty accessors; they draw nothing); a scene with none left is refused.
    """
    import shutil
    import tempfile

    from aliasing.atomic import atomic_dir
    from aliasing.texture import write_image

    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise OutputError(f"-o/--output {str(out)!r} is a file; give a folder to write the scene into")
    objects = [(k, o) for k, o in enumerate(scene.objects) if o.mesh.n_triangles > 0]
    if not objects:
        raise OutputError(f"{scene.source}: no object has triangles, so there is nothing to export; give the objects faces")
    stems = texture_file_names(dict.fromkeys(o.texture for _, o in objects))
    rel = [Path("textures") / f"{s}.{ext}" for s in stems.values() for ext in ("exr", "png")]
    rel += [Path(n) for n in ("mesh.obj", "mesh.mtl", "scene.gltf", "camera.json")]
    if inputs is None:
        inputs = scene_inputs(scene.source) if Path(scene.source).is_file() else []
    for r in rel:
        for i in inputs:
            if same_file(out / r, i):
                raise OutputError(f"-o/--output {str(out)!r}: writing {str(out / r)!r} would replace the input {str(i)!r}; "
                                  f"choose another output folder")
    if (out / "textures").is_symlink() or ((out / "textures").exists() and not (out / "textures").is_dir()):
        raise OutputError(f"-o/--output {str(out)!r}: its 'textures' is a link or a file, not a folder of its own; "
                          f"remove it or choose another output folder")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OutputError(f"cannot create the folder {str(out.parent)!r} ({e.strerror}); choose another -o/--output") from None

    def fill(stage: Path):
        (stage / "textures").mkdir()
        for n, s in stems.items():
            for ext in ("exr", "png"):
                write_image(stage / "textures" / f"{s}.{ext}", scene.textures[n].linear)
        obj, mtl = _obj(objects, stems)
        files = {"mesh.obj": obj, "mesh.mtl": mtl, "scene.gltf": json.dumps(_gltf(scene, objects, stems), indent=1)}
        cam = camera_conventions(scene.camera)
        cam["textures"] = {n: {"width": scene.textures[n].width, "height": scene.textures[n].height, "wrap": scene.textures[n].wrap,
                               "encoding_of_the_source": scene.textures[n].encoding, "exr": f"textures/{s}.exr", "png": f"textures/{s}.png"}
                           for n, s in stems.items()}
        cam["background"] = list(map(float, scene.render.background))
        if len(objects) < len(scene.objects):
            cam["left_out"] = {f"objects[{k}]": "no triangles (glTF forbids empty accessors; it draws nothing)"
                               for k in empty_objects(scene)}
        files["camera.json"] = json.dumps(cam, indent=1)
        for name, text in files.items():
            write_atomic(stage / name, text)

    if not out.exists():
        with atomic_dir(out) as stage:
            fill(stage)
    else:
        try:
            stage = Path(tempfile.mkdtemp(prefix=".export.", dir=str(out)))
        except OSError as e:
            raise OutputError(f"cannot write into {str(out)!r} ({e.strerror}); choose another -o/--output") from None
        try:
            fill(stage)
            (out / "textures").mkdir(exist_ok=True)
            for r in rel:  # renames within one folder: each file atomic, none can fail for space
                os.replace(stage / r, out / r)
        finally:
            shutil.rmtree(stage, ignore_errors=True)
    return [out / r for r in rel]


@dataclass(frozen=True)
class Score:
    """Metrics of a frame against the reference (the registry's names), and the alignment check."""

    metrics: dict
    alignment: object
    pixels: dict = field(default_factory=dict)
    notes: dict = field(default_factory=dict)


def _read_frame(path) -> tuple[np.ndarray, np.ndarray | None]:
    from aliasing.texture.colour_space import decode
    from aliasing.texture.io import read_image

    try:
        pixels, encoding = read_image(path)
    except AliasingError as e:
        raise AliasingError(str(e).replace("texture file", "frame")) from None
    a = np.asarray(pixels, dtype=np.float64)
    if a.ndim == 2:
        a = a[:, :, None]
    coverage = a[:, :, 3] > 0.5 if a.shape[2] == 4 else None
    rgb = a[:, :, :3] if a.shape[2] >= 3 else np.repeat(a[:, :, :1], 3, axis=2)
    return decode(rgb, encoding), coverage


def score_frame(scene, frame, *, coverage=None, metrics=None, check: bool = True, pixel_sets=()) -> Score:
    """Every single-frame metric of ``frame`` (a path, or an (H, W, 3) linear array) against the
    exact reference of ``scene``; the frame must line up with the scene (AlignmentError if not:
    `aliasing.render.check_peer_frame`, with the scene's absolute ceiling). The metrics are taken
    as a study takes them (`aliasing.metrics.measure`), over the default pixel set (interior) and,
    suffixed, any of ``pixel_sets``. ``check=False`` scores a frame that fails the alignment check
    (its verdict kept in ``Score.alignment``), but never one of another size, one that is not a
    numeric (H, W, C) image, or one holding NaN or inf (AlignmentError naming them): no metric
    of those means anything."""
    from aliasing.errors import AlignmentError
    from aliasing.metrics import METRICS, measure
    from aliasing.plan import make_plan
    from aliasing.render import check_peer_frame, render

    if isinstance(frame, (str, Path)):
        image, cov = _read_frame(frame)
        what = f"the frame {str(frame)!r}"
    else:
        image, cov, what = np.asarray(frame), None, "the frame"
        if image.dtype.kind not in "uif" or image.ndim not in (2, 3) or (image.ndim == 3 and not 1 <= image.shape[2] <= 4):
            raise AlignmentError(f"{what} must be a numeric (H, W) or (H, W, C) image with C in 1..4, got dtype {image.dtype} "
                                 f"and shape {image.shape}")
        image = image.astype(np.float64)
        if image.ndim == 2:
            image = image[:, :, None]
        if image.shape[2] < 3:
            image = np.repeat(image[:, :, :1], 3, axis=2)
    coverage = cov if coverage is None else coverage
    cam = scene.camera
    if image.shape[:2] != (cam.height, cam.width):  # (even with check=False: the metrics compare pixel by pixel)
        from aliasing.alignment import diagnose

        a = diagnose(image, np.zeros((cam.height, cam.width, 3)), np.zeros((cam.height, cam.width), bool))
        raise AlignmentError(f"{what} cannot be scored: {a.message}")
    names = [m for m, d in METRICS.items() if not d.needs_motion and m != "uv_error"] if metrics is None else list(metrics)
    plan = make_plan(scene, filter_name=PLAIN_FILTER, diagnostics=True, metrics=names)  # the Jacobian, for the masks
    ref = render(scene, filter_name="reference", plan=plan)
    frags = ref.fragments
    alignment = check_peer_frame(scene, frags, image, coverage, what, check=check)
    if alignment.verdict == "non-finite":  # (check=False: still refused, before any metric)
        raise AlignmentError(f"{what} {alignment.message}")
    # the study's own measurement (aliasing.metrics.measure: the registry, the pixel sets, the
    # under-sampled rule), with each pixel's pattern cells taken from the texture of its object
    ids = frags.object_id
    nu, nv = np.zeros(ids.shape + (1,)), np.zeros(ids.shape + (1,))
    for k, obj in enumerate(scene.objects):
        cu, cv = scene.textures[obj.texture].cell_counts
        nu[ids == k], nv[ids == k] = cu, cv
    row = measure(names, image[:, :, :3], ref.image, frags, (nu, nv), pixel_sets=pixel_sets)
    values = {n: float(row[n]) for n in names}
    pixels = {k: int(row[k]) for k in ("pixels", "undersampled_px", "resolvable_px", "covered_px", "edge_px")}
    notes = dict(note.split(": NaN, ", 1) for note in row["notes"].split("; ") if note)
    return Score(values, alignment, pixels, {k: v for k, v in notes.items() if k in names})
