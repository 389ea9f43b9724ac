"""Peer benchmark: each peer method's time beside ours on the same frames, with the accuracy of
both against the exact reference, so a reader sees what each costs and buys.

Every frame is made by `aliasing.render.render` from one rasterization of the scene (the
example floor of studies/oblique_plane.toml at ``--size``); the times are the shading stage, best
of ``--repeats``: ours the filter's pass, a peer's its own frame (GL: draw + read-back on
llvmpipe; OIIO: one TextureSystem call per pixel from Python, which overstates its cost; Mitsuba:
``mi.render``), without its setup (context, uploads, MIP builds), which is printed apart.

Run: ``python benchmarks/bench_peers.py [--size 256] [--repeats 3]`` (needs the ``peers`` extra).
"""

from __future__ import annotations

import argparse
import os
import tomllib
from pathlib import Path

import numpy as np

from aliasing.filters import FilterOptions
from aliasing.render import render
from aliasing.scene import parse_scene

ROOT = Path(__file__).resolve().parents[1]

#: (our method, its options, the peer doing the same job)
PAIRS = [("point", {}, "gl:nearest"), ("bilinear", {}, "gl:linear"), ("bilinear", {}, "oiio:nomip"),
         ("mip_nearest", {}, "gl:linear_mipmap_nearest"), ("mip_nearest", {}, "oiio:onelevel"),
         ("trilinear", {}, "gl:trilinear"), ("trilinear", {}, "oiio:trilinear"),
         ("aniso", {"max_aniso": 16}, "gl:aniso16"), ("aniso", {"max_aniso": 16}, "oiio:aniso"),
         ("supersample", {"supersample": 4}, "mitsuba:spp16"), ("supersample", {"supersample": 8}, "mitsuba:spp64"),
         ("supersample", {"supersample": 16}, "mitsuba:spp256")]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    data = tomllib.loads((ROOT / "studies" / "oblique_plane.toml").read_text())
    data["camera"]["resolution"] = [args.size, args.size]
    scene = parse_scene(data, base=ROOT / "studies")
    frags = render(scene, filter_name="bilinear", diagnostics=True).fragments  # with the Jacobian: every method shades these
    ref = render(scene, filter_name="reference", fragments=frags).image
    m = frags.mask

    def run(name, options):
        frames = [render(scene, filter_name=name, options=FilterOptions(**options), fragments=frags) for _ in range(args.repeats + 1)]
        best = min(f.timings["shade"] for f in frames[1:])  # the first is the warm-up (compilation, caches)
        rmse = float(np.sqrt(np.mean((frames[-1].image[m] - ref[m]) ** 2)))
        return best, rmse, frames[-1].timings.get("setup", 0.0)

    print(f"cores: {os.cpu_count()}; frame {args.size}x{args.size}, example oblique plane, {int(m.sum())} covered pixels; "
          f"times: shading stage, best of {args.repeats}")
    print(f"  {'ours':32s} {'time':>9s} {'rmse':>7s}   {'peer':26s} {'time':>9s} {'rmse':>7s} {'setup':>8s}   ours/peer")
    for name, options, peer in PAIRS:
        t_ours, e_ours, _ = run(name, options)
        t_peer, e_peer, setup = run(peer, {})
        label = name + (f" {options}" if options else "")
        print(f"  {label:32s} {t_ours * 1e3:7.2f}ms {e_ours:7.4f}   {peer:26s} {t_peer * 1e3:7.2f}ms {e_peer:7.4f} {setup * 1e3:6.1f}ms   "
              f"{t_ours / t_peer:7.2f}x")


if __name__ == "__main__":
    main()
