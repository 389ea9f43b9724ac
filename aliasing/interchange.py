"""Frames made elsewhere: a scene written for any renderer (`export_scene`), and a frame from any
renderer scored against the ground truth (`score_frame`), after a check that it lines up.

`export_scene` writes into one folder:

- ``scene.gltf``: every object as a glTF 2.0 mesh (world positions, our uv as TEXCOORD_0: glTF's
  uv origin is the image's top-left corner, like ours, so no flip), its texture as the material's
  baseColorTexture (the PNG), the wrap mode as the sampler's, and the camera as a perspective (or
  orthographic) camera node;
- ``mesh.obj`` + ``mesh.mtl``: the same meshes as Wavefront OBJ, with ``vt u (1 - v)``: OBJ and
  the renderers that read it put vt's v = 0 at the image's *bottom* row, ours is the top;
- ``textures/NAME.exr`` (linear light, float32) and ``textures/NAME.png`` (sRGB-encoded, 8-bit);
- ``camera.json``: the camera with every convention spelled out (handedness, axes, fov axis,
  pixel centres, v direction, depth range), its matrices, and what frame to send back.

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
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from aliasing.atomic import write_atomic
from aliasing.errors import AliasingError, OutputError
from aliasing.filters import PLAIN_FILTER

__all__ = ["export_scene", "score_frame", "Score", "camera_conventions"]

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


def _gltf(scene, tex_names) -> dict:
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

    names = list(tex_names)
    for k, obj in enumerate(scene.objects):
        m = obj.mesh
        ip = add(m.positions.astype(np.float32), 34962, "VEC3")
        it = add(m.uv.astype(np.float32), 34962, "VEC2")
        ii = add(m.triangles.astype(np.uint32).ravel(), 34963, "SCALAR", 5125)
        meshes.append({"name": f"object{k}", "primitives": [{"attributes": {"POSITION": ip, "TEXCOORD_0": it}, "indices": ii,
                                                            "material": names.index(obj.texture)}]})
        nodes.append({"name": f"object{k}", "mesh": k})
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
            "images": [{"uri": f"textures/{n}.png"} for n in names],
            "samplers": [{"magFilter": 9729, "minFilter": 9987, "wrapS": _GL_WRAP[t.wrap], "wrapT": _GL_WRAP[t.wrap]} for t in textures],
            "textures": [{"source": i, "sampler": i} for i in range(len(names))],
            "materials": [{"name": n, "pbrMetallicRoughness": {"baseColorTexture": {"index": i}, "metallicFactor": 0.0, "roughnessFactor": 1.0},
                           "extensions": {"KHR_materials_unlit": {}}} for i, n in enumerate(names)],
            "extensionsUsed": ["KHR_materials_unlit"],
            "extras": {"conventions": "see camera.json; the frame's value is the texture itself (an unlit surface)"}}


def _obj(scene, tex_names) -> tuple[str, str]:
    lines = ["# aliasing export: world positions; vt = (u, 1 - v) (OBJ's v = 0 is the image's bottom row); see camera.json",
             "mtllib mesh.mtl"]
    base = 1
    for k, obj in enumerate(scene.objects):
        m = obj.mesh
        lines.append(f"o object{k}")
        lines += [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in m.positions]
        lines += [f"vt {u:.9g} {1.0 - v:.9g}" for u, v in m.uv]
        lines.append(f"usemtl {obj.texture}")
        lines += [f"f {a + base}/{a + base} {b + base}/{b + base} {c + base}/{c + base}" for a, b, c in m.triangles]
        base += len(m.positions)
    mtl = [f"newmtl {n}\nKd 1 1 1\nKe 1 1 1\nmap_Kd textures/{n}.png\nmap_Ke textures/{n}.png" for n in tex_names]
    return "\n".join(lines) + "\n", "\n\n".join(mtl) + "\n"


def export_scene(scene, out_dir) -> list[Path]:
    """Write ``scene`` for another renderer into ``out_dir`` (created); returns the files written."""
    from aliasing.texture import write_image

    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise OutputError(f"-o/--output {str(out)!r} is a file; give a folder to write the scene into")
    try:
        (out / "textures").mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OutputError(f"cannot create the folder {str(out)!r} ({e.strerror}); choose another -o/--output") from None
    names = list(dict.fromkeys(o.texture for o in scene.objects))
    written = []
    for n in names:
        t = scene.textures[n]
        for ext in ("exr", "png"):
            written.append(write_image(out / "textures" / f"{n}.{ext}", t.linear))
    obj, mtl = _obj(scene, names)
    files = {"mesh.obj": obj, "mesh.mtl": mtl, "scene.gltf": json.dumps(_gltf(scene, names), indent=1)}
    cam = camera_conventions(scene.camera)
    cam["textures"] = {n: {"width": scene.textures[n].width, "height": scene.textures[n].height, "wrap": scene.textures[n].wrap,
                           "encoding_of_the_source": scene.textures[n].encoding, "exr": f"textures/{n}.exr", "png": f"textures/{n}.png"}
                       for n in names}
    cam["background"] = list(map(float, scene.render.background))
    files["camera.json"] = json.dumps(cam, indent=1)
    for name, text in files.items():
        write_atomic(out / name, text)
        written.append(out / name)
    return written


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
    exact reference of ``scene``; the frame must line up with the scene (AlignmentError if not).
    The metrics are taken as a study takes them (`aliasing.metrics.measure`), over the default pixel
    set (interior) and, suffixed, any of ``pixel_sets``."""
    from aliasing.metrics import METRICS, measure
    from aliasing.plan import make_plan
    from aliasing.render import check_peer_frame, render
    from aliasing.alignment import diagnose

    if isinstance(frame, (str, Path)):
        image, cov = _read_frame(frame)
        what = f"the frame {str(frame)!r}"
    else:
        image, cov, what = np.asarray(frame, dtype=np.float64), None, "the frame"
    coverage = cov if coverage is None else coverage
    names = [m for m, d in METRICS.items() if not d.needs_motion and m != "uv_error"] if metrics is None else list(metrics)
    plan = make_plan(scene, filter_name=PLAIN_FILTER, diagnostics=True, metrics=names)  # the Jacobian, for the masks
    ref = render(scene, filter_name="reference", plan=plan)
    frags = ref.fragments
    if check:
        alignment = check_peer_frame(scene, frags, image, coverage, what)
    else:
        from aliasing.render import own_bilinear

        alignment = diagnose(image, own_bilinear(scene, frags), frags.mask, coverage=coverage)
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
