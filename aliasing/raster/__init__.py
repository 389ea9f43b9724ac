"""Rasterization: clip, project, cover, interpolate. Produces `Fragments`.

Pipeline per object: world to camera space, clip against the near plane and a guard band (camera
space, before any division by z), project with x' = h x / z, y' = h y / z, then the compiled kernel
(`aliasing.raster.kernel`) covers pixel centres with a top-left rule, depth-tests on z' and
interpolates (u, v) perspective-correctly with the perspective-correct formula (docs/texture-mapping.md); the exact Jacobian is kept as
per-triangle terms and the per-pixel depth (`JacobianTerms`), made per pixel where it is read.
"""

from __future__ import annotations

import time

import numpy as np

from aliasing.camera import Camera, check_frame_memory
from aliasing.errors import SceneError
from aliasing.geometry.mesh import Mesh
from aliasing.raster.clip import clip_triangles
from aliasing.raster.fragments import Fragments, FrameBuffers, JacobianTerms, allocator
from aliasing.raster.kernel import BAND_ROWS, jacobian_terms, raster_kernel

__all__ = ["rasterize", "Fragments", "FrameBuffers", "JacobianTerms", "INTERPOLATIONS", "GUARD_BAND_PX"]

INTERPOLATIONS = ("perspective", "affine")

#: Projected coordinates are kept within this many pixels of the image centre by clipping in camera
#: space; far outside any image, so the cut edges never cover a pixel.
GUARD_BAND_PX = float(2**24)


def rasterize(meshes, camera: Camera, interpolation: str = "perspective", *, jacobian: bool = True, extras: bool = True,
              perspective_auto: bool = True, depth_test: bool = True, counters: dict | None = None,
              timings: dict | None = None, buffers: FrameBuffers | None = None) -> Fragments:
    """Rasterize one mesh or a sequence of meshes (object ids 0, 1, ...) seen by ``camera``.

    Parameters
    ----------
    meshes : Mesh or sequence of Mesh
    camera : Camera
    interpolation : {"perspective", "affine"}
        "affine" interpolates (u, v) with the screen-space barycentrics alpha' (the distortion the
        notes show); depth is always perspective-correct.
    jacobian : bool
        Compute the exact uv Jacobian's terms, ``Fragments.jacobian_terms`` (per pixel the depth
        ``Fragments.z``; ``Fragments.duv`` made from them on first use), else both are None:
        filters that ignore the footprint skip it.
    extras : bool
        Compute ``Fragments.z`` and ``Fragments.bary`` (else None, z kept with the Jacobian).
    perspective_auto : bool
        Skip the perspective correction for triangles whose three depths are equal (it is the
        identity there; rounding aside); False forces it everywhere.
    depth_test : bool
        Compare with the z-buffer; only safe to turn off when no two fragments overlap (the plan
        decides). Triangles then simply write, last one wins, and there is no z-buffer:
        ``Fragments.depth`` is None (8 of the ~65 bytes a pixel writes; the kernel 1.07-1.09x
        faster without them).
    counters : dict, optional
        Receives the stage counters: ``triangles``, ``clipped_triangles``, ``perspective_pixels``,
        ``depth_tests``, ``pixels_written``, ``jacobians``.
    timings : dict, optional
        Receives the stage times in seconds: ``setup`` (camera space, clipping, projection),
        ``allocate`` (the output buffers, uninitialised), ``kernel`` (filling, covering,
        interpolating, the coverage mask: the first touch of the buffers' memory is paid here;
        the triangles' Jacobian terms are part of ``setup``).
    buffers : FrameBuffers, optional
        Write the fragments into this reused memory instead of new arrays (no page faults after
        the first frame); the returned fragments are overwritten by the next frame made with it,
        and from then on refuse to make their ids or Jacobian (`Fragments.check_current`).
    """
    if interpolation not in INTERPOLATIONS:
        raise SceneError(f"interpolation must be one of {', '.join(INTERPOLATIONS)}, got {interpolation!r}")
    if isinstance(meshes, Mesh):
        meshes = [meshes]
    h, w = camera.height, camera.width
    get = allocator(buffers)  # (refuses a buffers= that is not FrameBuffers, by name)
    want_z = jacobian or extras  # the exact Jacobian is made of the depth z (`JacobianTerms`)
    wanted = [("raster_triangle", (h, w), np.int32), ("uv", (h, w, 2), np.float64), ("mask", (h, w), np.bool_)]
    wanted += [("depth", (h, w), np.float64)] if depth_test else []
    wanted += [("z", (h, w), np.float64)] if want_z else []
    wanted += [("bary", (h, w, 3), np.float64)] if extras else []
    if buffers is None or not all(buffers.holds(*x) for x in wanted):
        # (buffers that already hold every array this frame writes allocate nothing; reading
        # /proc/meminfo cost 0.18 ms of every 1024^2 frame of the example plane)
        check_frame_memory(w, h)
    t0 = time.perf_counter()
    planes = camera.clip_planes(GUARD_BAND_PX)
    all_pos, all_uv, all_tri, all_obj = [], [], [], []
    n_in = 0
    clip_stats = {}
    for obj, mesh in enumerate(meshes):
        pos, uv = mesh.corners()
        cam = camera.to_camera(pos.reshape(-1, 3)).reshape(-1, 3, 3)
        n_in += len(cam)
        cam, uv, src = clip_triangles(cam, uv, planes, clip_stats)
        all_pos.append(cam)
        all_uv.append(uv)
        all_tri.append(src.astype(np.int32))
        all_obj.append(np.full(len(src), obj, dtype=np.int32))
    t1 = time.perf_counter()
    # uninitialised: the kernel writes every pixel, band by band in parallel; numpy's
    # single-threaded fills and first touch of these ~64 MB (1024^2) were measured at 18 ms on the
    # 2-core machine, more than the covering itself
    arrays = {name: get(name, shape, dtype) for name, shape, dtype in wanted}
    depth = arrays.get("depth", np.empty((1, 1)))
    tri_out, uv_out, mask = arrays["raster_triangle"], arrays["uv"], arrays["mask"]
    zcam = arrays.get("z", np.empty((1, 1)))
    bary_out = arrays.get("bary", np.empty((1, 1, 3)))
    counts = np.zeros(((h + BAND_ROWS - 1) // BAND_ROWS, 3), dtype=np.int64)
    t2 = time.perf_counter()
    if not all_pos:  # no mesh: the kernel still fills the empty frame
        all_pos, all_uv, all_tri, all_obj = [np.zeros((0, 3, 3))], [np.zeros((0, 3, 2))], [np.zeros(0, np.int32)], [np.zeros(0, np.int32)]
    cam = np.ascontiguousarray(np.concatenate(all_pos))
    uv = np.ascontiguousarray(np.concatenate(all_uv))
    screen = camera.project(cam) if len(cam) else np.zeros((0, 3, 2))  # (T, 3, 2)
    sx, sy, zv = np.ascontiguousarray(screen[..., 0]), np.ascontiguousarray(screen[..., 1]), np.ascontiguousarray(cam[..., 2])
    affine = interpolation == "affine"
    terms = jacobian_terms(sx, sy, zv, uv, camera.is_perspective, affine, perspective_auto) if jacobian else None
    t3 = time.perf_counter()
    raster_kernel(sx, sy, zv, uv, float(camera.near), float(camera.far), camera.is_perspective, affine, want_z, extras, perspective_auto,
                  depth_test, depth, zcam, tri_out, uv_out, bary_out, mask, counts)
    t4 = time.perf_counter()
    if timings is not None:
        timings.update(setup=(t1 - t0) + (t3 - t2), allocate=t2 - t1, kernel=t4 - t3)
    if counters is not None:
        tot = counts.sum(axis=0)
        counters.update(triangles=n_in, clipped_triangles=clip_stats.get("cut", 0), culled_triangles=clip_stats.get("dropped", 0), perspective_pixels=int(tot[0]), depth_tests=int(tot[1]),
                        pixels_written=int(tot[2]), jacobians=int(tot[2]) if jacobian else 0)
    if buffers is not None:
        buffers.generation += 1  # (fragments of an earlier frame in these buffers refuse to make ids or the Jacobian)
    return Fragments(
        mask=mask, depth=depth if depth_test else None, z=zcam if want_z else None, raster_triangle=tri_out, uv=uv_out,
        bary=bary_out if extras else None, source_triangle=np.concatenate(all_tri), source_object=np.concatenate(all_obj),
        jacobian_terms=None if terms is None else JacobianTerms(tri_out.reshape(-1), zcam.reshape(-1), *terms), buffers=buffers,
        generation=0 if buffers is None else buffers.generation,
    )
