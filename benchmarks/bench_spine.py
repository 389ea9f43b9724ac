"""Spine benchmark: a 1024^2 frame of the example oblique plane (point, bilinear) against OpenGL on
Mesa llvmpipe, and random bilinear lookups against scipy.ndimage.map_coordinates; with the machine's
floors for both (the rasterizer's bytes set by memset; the lookups' texels read by a plain loop, and a
bare bilinear loop on the same and on an in-cache 64^2 texture, so memory and arithmetic show apart).

Run: ``python benchmarks/bench_spine.py`` (needs the ``bench`` extra and Mesa's EGL). Each line
prints this project's time, the peer's time measured in the same run, and the ratio.
"""

from __future__ import annotations

import argparse
import math
import os
import tomllib
from pathlib import Path

import numpy as np
import scipy.ndimage as ndi
from numba import njit, prange


from aliasing.peers import GLRenderer, best_interleaved, best_of
from aliasing.filters import get_filter
from aliasing.raster import FrameBuffers
from aliasing.render import render
from aliasing.scene import parse_scene
from aliasing.texture import checkerboard

ROOT = Path(__file__).resolve().parents[1]


def frames(size: int, repeats: int):
    """Each footprint-free filter's 1024^2 frame against llvmpipe's, both in their best honest
    configuration: frame memory reused between frames (our `FrameBuffers`, GL's framebuffer
    and ``read_into``), no depth test (one plane: our planner skips the z-buffer). Our frame
    into new memory every time is printed beside it."""
    data = tomllib.loads((ROOT / "studies" / "oblique_plane.toml").read_text())
    data["camera"]["resolution"] = [size, size]
    scene = parse_scene(data, base=ROOT / "studies")
    cam = scene.camera
    gl = GLRenderer(size, size)
    buffers = FrameBuffers()
    print(f"frame {size}x{size}, example oblique plane; peer: OpenGL 3.3 on {gl.renderer} (no depth test, readback into kept memory)")
    print(f"  {'filter':10s} {'aliasing':>10s} {'llvmpipe':>10s} {'ratio':>7s}   {'new memory':>10s}   agreement")
    for name in ("point", "bilinear"):
        gl.setup(cam, [o.mesh for o in scene.objects], [scene.textures[o.texture] for o in scene.objects],
                 {"point": "nearest", "bilinear": "linear"}[name])
        t = best_interleaved({"ours": lambda: render(scene, filter_name=name, buffers=buffers),
                              "fresh": lambda: render(scene, filter_name=name),
                              "gl": lambda: gl.frame(readback=True, depth_test=False, reuse=True)}, rounds=max(1, repeats // 2))
        img_gl = gl.frame()[:, :, :3]
        frame = render(scene, filter_name=name)
        m = frame.mask
        within = np.mean(np.abs(img_gl[m] - frame.image[m]).max(axis=1) <= 1 / 255)
        print(f"  {name:10s} {t['ours'] * 1e3:8.1f}ms {t['gl'] * 1e3:8.1f}ms {t['ours'] / t['gl']:6.2f}x   {t['fresh'] * 1e3:8.1f}ms   "
              f"{within:.4f} of covered pixels within 1/255")
        r = render(scene, filter_name=name, buffers=buffers).timings
        print(f"  {'':10s} stages (reused memory): raster {r['raster'] * 1e3:.1f} ms, shade {r['shade'] * 1e3:.1f} ms")


def raster_stages(size: int, repeats: int):
    """The rasterizer alone on the example plane, per stage (best of ``repeats`` each), with the
    Jacobian (footprint filters) and without (point, bilinear), on 1 thread and on all of them."""
    import numba

    from aliasing.raster import rasterize

    data = tomllib.loads((ROOT / "studies" / "oblique_plane.toml").read_text())
    data["camera"]["resolution"] = [size, size]
    scene = parse_scene(data, base=ROOT / "studies")
    meshes = [o.mesh for o in scene.objects]
    full = numba.get_num_threads()
    print(f"rasterizer {size}x{size}, example oblique plane (coverage, perspective-correct uv, exact Jacobian), best of {repeats} per stage")
    for threads in sorted({1, full}):
        numba.set_num_threads(threads)
        for jac in (True, False):
            for reuse in (True, False):
                buffers = FrameBuffers() if reuse else None
                best = {}
                for _ in range(repeats):
                    t = {}
                    rasterize(meshes, scene.camera, jacobian=jac, extras=False, depth_test=False, timings=t, buffers=buffers)
                    best = {k: min(v, best.get(k, v)) for k, v in t.items()}
                total = best_of(lambda: rasterize(meshes, scene.camera, jacobian=jac, extras=False, depth_test=False, buffers=buffers), repeats)
                split = ", ".join(f"{k} {v * 1e3:.2f} ms" for k, v in best.items())
                print(f"  {threads} thread(s), {'with' if jac else 'without'} Jacobian, {'reused' if reuse else 'new'} memory: "
                      f"{total * 1e3:6.2f} ms ({split})")
                if jac:  # the Jacobian is kept as terms (`JacobianTerms`); made into a (H, W, 2, 2) buffer it costs this more
                    full_duv = best_of(lambda: rasterize(meshes, scene.camera, jacobian=True, extras=False, depth_test=False,
                                                         buffers=buffers).duv, repeats)
                    print(f"  {'':10s} and the Jacobian made into a (H, W, 2, 2) buffer as well (Fragments.duv, what the "
                          f"footprint filters do not need): {full_duv * 1e3:6.2f} ms")
    # the machine's floor for this kernel: the same bytes written by memset (numpy's fill of a byte
    # view: glibc's, which writes whole cache lines without reading them first), nothing computed
    buffers = FrameBuffers()
    rasterize(meshes, scene.camera, jacobian=True, extras=False, depth_test=False, buffers=buffers)
    scratch = np.zeros(buffers.nbytes(), np.uint8)  # kept memory, as the reused buffers are
    floor = best_of(lambda: scratch.fill(0), repeats)
    print(f"  write floor: as many bytes as its buffers ({scratch.size / 1e6:.0f} MB) set by memset in kept memory (one thread), "
          f"nothing computed: {floor * 1e3:6.2f} ms")
    numba.set_num_threads(full)


@njit(parallel=True, cache=True)
def _gather_floor(tex, uv, out):
    """The bilinear lookups' memory traffic alone: each lookup's four texels (two rows of the
    texture, no wrap, no weights) summed, channel 0 only."""
    h, w = tex.shape[0], tex.shape[1]
    for k in prange(uv.shape[0]):
        i = min(np.int64(uv[k, 0] * w), w - 2)
        j = min(np.int64(uv[k, 1] * h), h - 2)
        out[k] = tex[j, i, 0] + tex[j, i + 1, 0] + tex[j + 1, i, 0] + tex[j + 1, i + 1, 0]


@njit(parallel=True, cache=True, error_model="numpy")
def _bilinear_floor(tex, uv, out):
    """The arithmetic floor of a bilinear lookup: the bilinear formula for 3 channels with repeat
    wrap only (no other wrap modes, no border colour, no prefetch, no input checks), each
    lookup written to out (N, 3) float64 as `sample` writes it."""
    h, w = tex.shape[0], tex.shape[1]
    buf = tex.reshape(-1)
    for k in prange(uv.shape[0]):
        x, y = uv[k, 0] * w - 0.5, uv[k, 1] * h - 0.5
        fi, fj = math.floor(x), math.floor(y)
        a, b = x - fi, y - fj
        i0, j0 = np.int64(fi), np.int64(fj)
        i1, j1 = i0 + 1, j0 + 1
        i0 = i0 + w if i0 < 0 else i0
        j0 = j0 + h if j0 < 0 else j0
        i1 = i1 - w if i1 >= w else i1
        j1 = j1 - h if j1 >= h else j1
        o00, o10, o01, o11 = (j0 * w + i0) * 3, (j0 * w + i1) * 3, (j1 * w + i0) * 3, (j1 * w + i1) * 3
        w00, w10, w01, w11 = (1 - a) * (1 - b), a * (1 - b), (1 - a) * b, a * b
        for ch in range(3):
            out[k, ch] = w00 * buf[o00 + ch] + w10 * buf[o10 + ch] + w01 * buf[o01 + ch] + w11 * buf[o11 + ch]


def lookups(n: int, size: int, repeats: int):
    rng = np.random.default_rng(0)
    tex = checkerboard(size, 16)
    uv = rng.random((n, 2))
    sample = get_filter("bilinear")
    lin = tex.linear
    rows, cols = uv[:, 1] * size - 0.5, uv[:, 0] * size - 0.5

    def peer():
        for c in range(lin.shape[2]):
            ndi.map_coordinates(lin[..., c], [rows, cols], order=1, mode="grid-wrap")

    ours = best_of(lambda: sample(tex, uv, None), repeats)
    theirs = best_of(peer, repeats)
    out = np.empty(n)
    floor = best_of(lambda: _gather_floor(lin, uv, out), repeats)
    rgb = np.empty((n, 3))
    _bilinear_floor(lin, uv, rgb)
    assert np.array_equal(rgb, sample(tex, uv, None)), "the bare loop must compute the library's values"
    arith = best_of(lambda: _bilinear_floor(lin, uv, rgb), repeats)
    small = checkerboard(64, 16)
    ours_small = best_of(lambda: sample(small, uv, None), repeats)
    arith_small = best_of(lambda: _bilinear_floor(small.linear, uv, rgb), repeats)
    print(f"random bilinear lookups, {size}^2 RGB float32 texture, {n} lookups; peer: scipy.ndimage.map_coordinates(order=1, mode='grid-wrap')")
    print(f"  aliasing {n / ours / 1e6:8.2f} M lookups/s   scipy {n / theirs / 1e6:8.2f} M lookups/s   speed-up {theirs / ours:.2f}x")
    print(f"  gather floor (a plain loop reading each lookup's four texels, no prefetch, no weights): {n / floor / 1e6:8.2f} M lookups/s")
    print(f"  bare bilinear loop (repeat wrap only, no border, no prefetch, no checks): {n / arith / 1e6:8.2f} M lookups/s")
    print(f"  on a 64^2 texture (in cache: the arithmetic alone): aliasing {n / ours_small / 1e6:8.2f}   bare loop {n / arith_small / 1e6:8.2f} M lookups/s")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    print(f"cores: {os.cpu_count()}")
    frames(args.size, args.repeats)
    raster_stages(args.size, args.repeats)
    lookups(1 << 20, 1024, args.repeats)


if __name__ == "__main__":
    main()
