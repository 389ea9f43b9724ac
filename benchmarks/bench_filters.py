"""Filtering benchmark: MIP build against OpenImageIO, and 1024^2 frames of the example plane for
the MIP filters against OpenGL's LINEAR_MIPMAP_NEAREST / LINEAR_MIPMAP_LINEAR on Mesa llvmpipe.

Run: ``python benchmarks/bench_filters.py`` (needs the ``bench`` extra). Each line prints this
project's time, the peer's in the same run, and the ratio.
"""

from __future__ import annotations

import sys
import tomllib
from pathlib import Path

import numpy as np
import OpenImageIO as oiio


from aliasing.peers import GLRenderer, best_of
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


def frames(size: int = 1024, repeats: int = 5):
    data = tomllib.loads((ROOT / "studies" / "oblique_plane.toml").read_text())
    data["camera"]["resolution"] = [size, size]
    scene = parse_scene(data, base=ROOT / "studies")
    gl = GLRenderer(size, size)
    tex = scene.textures[scene.objects[0].texture]
    print(f"frame {size}x{size}, example oblique plane; peer: OpenGL 3.3 on {gl.renderer}")
    for name in ("mip_nearest", "trilinear"):
        ours = best_of(lambda: render(scene, filter_name=name), repeats)
        gl.setup(scene.camera, [o.mesh for o in scene.objects], tex, name)
        theirs = best_of(lambda: gl.frame(readback=True), repeats)
        img = gl.frame()
        fr = render(scene, filter_name=name)
        m = fr.mask
        d = np.abs(img[m] - fr.image[m]).max(axis=1)
        print(f"  {name:12s} aliasing {ours * 1e3:7.1f} ms  llvmpipe {theirs * 1e3:7.1f} ms  ratio {ours / theirs:5.2f}x  "
              f"pixels within 1/255: {np.mean(d <= 1 / 255):.3f}, within 0.05: {np.mean(d <= 0.05):.3f}")


if __name__ == "__main__":
    mip_build()
    frames()
