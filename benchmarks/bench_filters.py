"""Filtering benchmark: MIP build against OpenImageIO, and 1024^2 frames of the example plane (then
of a plane reaching the horizon) for every filter against the closest mode of OpenGL on Mesa
llvmpipe (NEAREST ... LINEAR_MIPMAP_LINEAR, and LINEAR_MIPMAP_LINEAR with 16x anisotropy).

Run: ``python benchmarks/bench_filters.py [--no-horizon]`` (needs the ``bench`` extra). Each line prints this
project's time, the peer's in the same run, and the ratio.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import OpenImageIO as oiio


from aliasing.peers import GLRenderer, best_interleaved, best_of
from aliasing.raster import FrameBuffers
from aliasing.render import render
from aliasing.scene import parse_scene
from aliasing.texture import Texture
from aliasing.texture.pyramid import MipPyramid

ROOT = Path(__file__).resolve().parents[1]


def mip_build(size: int = 2048, repeats: int = 7):
    arr = np.random.default_rng(0).random((size, size, 3)).astype(np.float32)
    tex = Texture(arr)
    buf = oiio.ImageBuf(arr)

    def ours():
        MipPyramid(tex).nbytes()  # builds every level

    def peer():
        src, w = buf, size
        while w > 1:
            w //= 2
            src = oiio.ImageBufAlgo.resample(src, roi=oiio.ROI(0, w, 0, w, 0, 1, 0, 3))

    a, b = best_of(ours, repeats), best_of(peer, repeats)
    print(f"MIP build {size}^2 RGB float32: aliasing {a * 1e3:.1f} ms, OpenImageIO ImageBufAlgo.resample per level "
          f"{b * 1e3:.1f} ms, ratio {a / b:.2f}x (below 1 is faster)")


def _gl_closest() -> dict:
    """Our method -> the gl: mode that implements its rule (each gl: method's ``closest``), trilinear
    for the filters GL has no state for (and the reference); anisotropic GL is timed apart."""
    from aliasing.methods import describe, method_names, peer_names

    own = {describe(p).closest: p.split(":", 1)[1] for p in peer_names() if p.startswith("gl:") and not p.startswith("gl:aniso")}
    return {n: own.get(n, "trilinear") for n in method_names(peers=False)}


GL_CLOSEST = _gl_closest()


def _scene(size: int, obliquity: float | None = None):
    data = tomllib.loads((ROOT / "studies" / "oblique_plane.toml").read_text())
    data["camera"]["resolution"] = [size, size]
    if obliquity is not None:
        data["objects"][0]["obliquity"] = obliquity
        data["objects"][0]["size"] = 2000.0  # reaches the horizon
        data["objects"][0]["repeats"] = 1000.0
    return parse_scene(data, base=ROOT / "studies")


def frames(size: int = 1024, repeats: int = 3, obliquity: float | None = None, names=tuple(GL_CLOSEST)):
    """Each method's frame against llvmpipe's mode implementing its rule, both in their best
    honest configuration (frame memory kept between frames, no depth test for the one plane),
    measured in interleaved rounds; our frame into new memory is printed beside it."""
    scene = _scene(size, obliquity)
    gl = GLRenderer(size, size)
    textures = [scene.textures[o.texture] for o in scene.objects]
    buffers = FrameBuffers()
    what = "example oblique plane" if obliquity is None else f"plane at {obliquity} degrees reaching the horizon"
    print(f"frame {size}x{size}, {what}; peer: OpenGL 3.3 on {gl.renderer} (no depth test, readback into kept memory)")
    gl_times = {}
    for mode in ("nearest", "linear", "linear_mipmap_nearest", "trilinear", "aniso16"):
        gl.setup(scene.camera, [o.mesh for o in scene.objects], textures, mode)
        gl_times[mode] = best_of(lambda: gl.frame(readback=True, depth_test=False, reuse=True), repeats)
    print(f"  llvmpipe LINEAR_MIPMAP_LINEAR with 16x anisotropy: {gl_times['aniso16'] * 1e3:.1f} ms")
    for name in names:
        peer = GL_CLOSEST[name]
        gl.setup(scene.camera, [o.mesh for o in scene.objects], textures, peer)
        t = best_interleaved({"ours": lambda: render(scene, filter_name=name, buffers=buffers),
                              "fresh": lambda: render(scene, filter_name=name),
                              "gl": lambda: gl.frame(readback=True, depth_test=False, reuse=True)}, rounds=repeats, repeats=2)
        theirs = min(t["gl"], gl_times[peer])
        line = (f"  {name:12s} aliasing {t['ours'] * 1e3:8.1f} ms (new memory {t['fresh'] * 1e3:6.1f})   llvmpipe {peer:22s} "
                f"{theirs * 1e3:7.1f} ms  ratio {t['ours'] / theirs:6.2f}x")
        if name in ("rip", "aniso", "ewa", "sat"):
            r = t["ours"] / gl_times["aniso16"]
            line += f"   vs llvmpipe 16x aniso: {r:.2f}x" if r >= 0.01 else f"   vs llvmpipe 16x aniso: {r:.2g}x"
            line += f" ({1 / r:.1f}x faster)" if r < 1 else ""
        print(line)
    t = best_interleaved({"tri": lambda: render(scene, filter_name="trilinear", buffers=buffers),
                          "ref": lambda: render(scene, filter_name="reference", buffers=buffers)}, rounds=repeats, repeats=2)
    print(f"  reference (exact box average) costs {t['ref'] / t['tri']:.1f} trilinear frames (target at most 10)")


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--no-horizon", action="store_true",
                    help="skip the plane reaching the horizon (llvmpipe's 16x aniso frame of it takes 2-4 min, best of 3)")
    ap.add_argument("--rounds", type=int, default=5,
                    help="interleaved rounds per filter on the example plane (two frames each; best taken): the machine's "
                         "noise comes in bursts that three rounds did not always outlast")
    args = ap.parse_args()
    mip_build()
    frames(repeats=args.rounds)
    if not args.no_horizon:
        frames(obliquity=85.0)
