"""``mitsuba:`` methods: Mitsuba 3 path-traces the scene, ``mitsuba:sppN`` samples per pixel.

Each object is a mesh whose surface emits its texture (an ``area`` emitter with a ``bitmap``
radiance: raw linear texels, bilinear texture filter, the texture's wrap mode), seen by a
``perspective`` sensor through a ``box`` pixel filter of radius 1/2 (each sample counts for the
pixel it falls in only) with a ``stratified`` sampler (jittered, seed 0), and traced by ``path``
with ``max_depth = 1`` (only what the eye sees directly: nothing is lit, nothing reflects). A
pixel's value is thus the mean of N bilinear texture values at N stratified points of the
pixel, each at its *exact* perspective uv: a path tracer's supersampling, with no MIP-mapping
(Mitsuba's bitmap has none), on the same axes as the prefiltering filters. N is spelled in the
name (``mitsuba:spp16``, ``mitsuba:spp64``, ``mitsuba:spp256``; any N in 1..4096), so a table
holds one name per sample count. No `FilterOptions` field is honoured. Variant ``scalar_rgb``
(C++, all cores).

Conventions, derived and tested on an asymmetric scene (tests/test_peers_mitsuba.py): the mesh
is given in world space (the world is right-handed in both) and the sensor is
``look_at(position, target, up)`` with ``fov_axis = "y"``, which is this project's camera; the
film's row 0 is the top. Mitsuba's area emitter emits on the side its face normal points to, so
each triangle is wound to face the eye. A bitmap built from an array puts its row 0 at v = 0,
as ours, so the texels go in as they are (with the rows reversed, the alignment check names the
frame "texture v flipped": measured 0.009 against 0.19 as given on the asymmetric scene). The
film's alpha is the fraction of samples that hit a surface; colours are divided by it (the
texture's mean over the covered part of the pixel) and coverage is alpha >= 1/2, like our
pixel-centre rule up to the silhouettes' pixels.
"""

from __future__ import annotations

import time

import numpy as np

from aliasing.errors import FilterError
from aliasing.peers.base import MethodInfo, PeerFamily, PeerImage, check_wrap, composite, integer_suffix

__all__ = ["FAMILY", "MAX_SPP", "VARIANT"]

MAX_SPP = 4096
VARIANT = "scalar_rgb"
_VALID = f"mitsuba:sppN with N samples per pixel in [1, {MAX_SPP}] (e.g. mitsuba:spp16, mitsuba:spp64, mitsuba:spp256)"


def parse(mode: str) -> str:
    n = integer_suffix(mode, "spp", 1, MAX_SPP, f"mitsuba:{mode}", _VALID)
    if n is None:
        raise FilterError(f"unknown Mitsuba mode mitsuba:{mode}; valid: {_VALID}")
    return f"spp{n}"


def describe(mode: str) -> MethodInfo:
    n = int(mode[3:])
    return MethodInfo(f"mitsuba:{mode}", summary=f"Mitsuba 3 ({VARIANT}) path tracer: {n} stratified samples per pixel, box pixel filter, "
                                                f"bilinear texture lookups at the exact uv",
                      citation="Mitsuba 3 (Jakob et al. 2022): path, area emitter, bitmap, box rfilter, stratified sampler", module=__name__,
                      storage="1", storage_ratio=1.0, cost=float(n), texels=4.0 * n, compile_group="mitsuba", family="mitsuba", closest="supersample")


def _facing(mesh, eye) -> np.ndarray:
    """Triangles (M, 3) wound so that their normal (right-hand rule) points towards the eye."""
    p = mesh.positions[mesh.triangles]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    away = np.einsum("ij,ij->i", n, np.asarray(eye) - p[:, 0]) < 0
    tris = mesh.triangles.copy()
    tris[away] = tris[away][:, [0, 2, 1]]
    return tris


def _mesh(mi, k, mesh, eye, emitter):
    m = mi.Mesh(f"object{k}", len(mesh.positions), len(mesh.triangles), has_vertex_normals=False, has_vertex_texcoords=True)
    params = mi.traverse(m)
    params["vertex_positions"] = mesh.positions.astype(np.float32).ravel().tolist()
    params["vertex_texcoords"] = mesh.uv.astype(np.float32).ravel().tolist()
    params["faces"] = _facing(mesh, eye).astype(np.uint32).ravel().tolist()
    params.update()
    props = mi.Properties()
    props["emitter"] = mi.load_dict(emitter)
    props["bsdf"] = mi.load_dict({"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.0, 0.0, 0.0]}})
    return _with_props(mi, m, props)


def _with_props(mi, mesh, props):
    """``mesh`` again, built with ``props`` (its emitter and BSDF: ``mi.Mesh`` takes them at construction only)."""
    m = mi.Mesh(mesh.id(), mesh.vertex_count(), mesh.face_count(), props=props, has_vertex_normals=False, has_vertex_texcoords=True)
    src, dst = mi.traverse(mesh), mi.traverse(m)
    for key in ("vertex_positions", "vertex_texcoords", "faces"):
        dst[key] = src[key]
    dst.update()
    return m


def draw(scene, mode: str, fragments=None, options=None) -> PeerImage:
    from aliasing.components import require

    require("mitsuba")
    import mitsuba as mi

    cam = scene.camera
    if not cam.is_perspective:
        raise FilterError(f"mitsuba:{mode} renders the perspective camera only; use camera.projection = \"perspective\" or another method")
    spp = int(mode[3:])
    t0 = time.perf_counter()
    mi.set_variant(VARIANT)
    T = mi.ScalarTransform4f
    d = {"type": "scene", "integrator": {"type": "path", "max_depth": 1},
         "sensor": {"type": "perspective", "fov": float(cam.fov_y), "fov_axis": "y", "near_clip": float(cam.near), "far_clip": float(cam.far),
                    "to_world": T().look_at(origin=list(map(float, cam.position)), target=list(map(float, cam.target)),
                                            up=list(map(float, cam.up))),
                    "film": {"type": "hdrfilm", "width": cam.width, "height": cam.height, "rfilter": {"type": "box"},
                             "pixel_format": "rgba", "component_format": "float32"},
                    "sampler": {"type": "stratified", "sample_count": spp, "jitter": True, "seed": 0}}}
    for k, obj in enumerate(scene.objects):
        tex = scene.textures[obj.texture]
        wrap = check_wrap(tex, {"repeat": "repeat", "clamp": "clamp", "mirror": "mirror"}, f"mitsuba:{mode}")
        lin = np.asarray(tex.linear, dtype=np.float32)
        rgb = lin[:, :, :3] if lin.shape[2] >= 3 else np.repeat(lin[:, :, :1], 3, axis=2)
        # row 0 at v = 0, as ours (reversed rows: "texture v flipped"); a copy: Bitmap takes only writeable arrays, the texture's are read-only
        bitmap = mi.Bitmap(np.array(rgb, dtype=np.float32, order="C"))
        emitter = {"type": "area", "radiance": {"type": "bitmap", "bitmap": bitmap, "raw": True, "filter_type": "bilinear", "wrap_mode": wrap}}
        d[f"object{k}"] = _mesh(mi, k, obj.mesh, cam.position, emitter)
    mscene = mi.load_dict(d)
    t1 = time.perf_counter()
    img = np.array(mi.render(mscene, spp=spp), dtype=np.float64)
    t2 = time.perf_counter()
    alpha = img[:, :, 3]
    coverage = alpha >= 0.5
    with np.errstate(divide="ignore", invalid="ignore"):
        rgb = np.where(alpha[..., None] > 0, img[:, :, :3] / alpha[..., None], 0.0)
    return PeerImage(composite(rgb, coverage, scene.render.background), coverage, {"setup": t1 - t0, "shade": t2 - t1})


FAMILY = PeerFamily("mitsuba", f"Mitsuba 3 ({VARIANT}): the scene path-traced with N stratified samples per pixel, box pixel filter",
                    "mitsuba", ("spp16", "spp64", "spp256"), _VALID, parse, draw, describe)
