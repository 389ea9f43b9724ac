"""Peer test: the reference against Mitsuba 3 (scalar_rgb, box pixel filter) on a scene with
silhouettes and an interpenetration. Skipped when mitsuba is not installed (it is in the test extra).

Mitsuba renders the same triangles (written as a PLY with the same (u, v)) as one-sided area
emitters whose radiance is the texture's cells (a nearest-filtered, repeating bitmap: the same
piecewise-constant pattern the reference integrates), with a black BSDF so no light is reflected,
in front of a constant environment of the background colour. A pixel of its image is then the
Monte Carlo box average of what the pixel sees: the quantity the reference computes exactly.
"""

import numpy as np
import pytest

mi = pytest.importorskip("mitsuba")

from test_reference_silhouettes import BG, _ref, _silhouette_scene  # noqa: E402

SPP = 4096


def _write_ply(path, mesh, cam):
    """The mesh as an ASCII PLY (x, y, z, u, v per corner), every triangle wound to face the eye
    (Mitsuba's area emitters emit on their front side only)."""
    pos, uv = mesh.corners()
    pos, uv = pos.reshape(-1, 3, 3).copy(), uv.reshape(-1, 3, 2).copy()
    n = np.cross(pos[:, 1] - pos[:, 0], pos[:, 2] - pos[:, 0])
    back = np.einsum("ij,ij->i", n, pos.mean(axis=1) - np.asarray(cam.position, float)) > 0
    pos[back], uv[back] = pos[back][:, ::-1], uv[back][:, ::-1]
    lines = ["ply", "format ascii 1.0", f"element vertex {3 * len(pos)}"] + [f"property float {c}" for c in "xyzuv"]
    lines += [f"element face {len(pos)}", "property list uchar int vertex_indices", "end_header"]
    lines += [" ".join(repr(float(a)) for a in (*pos[t, k], *uv[t, k])) for t in range(len(pos)) for k in range(3)]
    lines += [f"3 {3 * t} {3 * t + 1} {3 * t + 2}" for t in range(len(pos))]
    path.write_text("\n".join(lines) + "\n")


def test_reference_agrees_with_mitsuba_box_filtered_render(tmp_path):
    mi.set_variant("scalar_rgb")
    cam, meshes, textures = _silhouette_scene()
    scene = {"type": "scene", "integrator": {"type": "direct"},
             "sensor": {"type": "perspective", "fov": cam.fov_y, "fov_axis": "y", "near_clip": cam.near, "far_clip": cam.far,
                        "to_world": mi.ScalarTransform4f().look_at(origin=list(cam.position), target=list(cam.target), up=list(cam.up)),
                        "film": {"type": "hdrfilm", "width": cam.width, "height": cam.height, "rfilter": {"type": "box"},
                                 "pixel_format": "rgb"},
                        "sampler": {"type": "independent", "sample_count": SPP, "seed": 17}},
             "background": {"type": "constant", "radiance": {"type": "rgb", "value": list(BG)}}}
    for k, (mesh, tex) in enumerate(zip(meshes, textures)):
        _write_ply(tmp_path / f"m{k}.ply", mesh, cam)
        cells = np.ascontiguousarray(tex.cells()[..., :3], dtype=np.float32)  # row j is v in [j, j + 1) / n_v, as ours
        scene[f"m{k}"] = {"type": "ply", "filename": str(tmp_path / f"m{k}.ply"),
                          "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.0, 0.0, 0.0]}},
                          "emitter": {"type": "area", "radiance": {"type": "bitmap", "bitmap": mi.Bitmap(cells), "raw": True,
                                                                   "filter_type": "nearest", "wrap_mode": "repeat"}}}
    theirs = np.array(mi.render(mi.load_dict(scene)), dtype=np.float64)[..., :3]
    ours, stats, _ = _ref(cam, meshes, textures)
    assert stats["fallbacks"] == 0 and stats["edge_pixels"] > 20
    # a pixel's SPP uniform samples of colours within a range dc have a standard deviation of at
    # most dc / (2 sqrt(SPP)) (a two-valued split in equal parts): 5 of those per pixel, and the
    # RMS over the image at most one (most pixels see one colour and have none)
    colours = np.concatenate([t.cells()[..., :3].reshape(-1) for t in textures] + [np.asarray(BG)])
    sd = (colours.max() - colours.min()) / (2 * np.sqrt(SPP))
    err = np.abs(ours - theirs)
    assert err.max() <= 5 * sd, (err.max(), 5 * sd)
    assert np.sqrt(np.mean(err**2)) <= sd
