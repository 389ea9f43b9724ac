"""Write ``uv_grid.png``: the checker the example scenes map (512 x 384 texels, 32-texel checks).

Run ``python studies/textures/make_uv_grid.py`` (from the repository root, the package importable)
to rewrite it; the output is deterministic.

A two-tone checker whose light checks say where they are, so a picture shows how a mapping lays the
texture out: the hue runs with u from red (u = 0) to violet (u = 1) and stops short of red again, so
the u = 0 = 1 seam of a wrapped mapping is a colour jump; the light checks darken with v (bright at
v = 0, the texture's top row), so the texture's up is visible; a thin dark line marks every 128-texel
cell, the 4 x 3 cells of the cube's cross (``aliasing.geometry.mappings.CUBE_FACES``), so the
cube's faces and its cut edges show. Dark checks are a constant near-black. Colours are chosen in
sRGB and the file is written sRGB-encoded (8 bit), as ``aliasing.texture.io.write_image`` writes
linear light.
"""

from __future__ import annotations

import colorsys
from pathlib import Path

import numpy as np

from aliasing.texture.colour_space import decode
from aliasing.texture.io import write_image

OUT = Path(__file__).resolve().parent / "uv_grid.png"
W, H, CHECK, CELL = 512, 384, 32, 128


def uv_grid() -> np.ndarray:
    """The texture in linear light, (H, W, 3) float64."""
    j, i = np.mgrid[0:H, 0:W]
    u, v = (i + 0.5) / W, (j + 0.5) / H  # texel centres (docs/texture-mapping.md)
    light = ((i // CHECK) + (j // CHECK)) % 2 == 0
    hue = 0.8 * u
    value = 1.0 - 0.45 * v
    rgb = np.array([colorsys.hsv_to_rgb(h, 0.65, 1.0) for h in hue[0]])  # hue depends on the column only
    srgb = np.where(light[..., None], rgb[None, :, :] * value[..., None], 0.12)
    border = (i % CELL == 0) | (i % CELL == CELL - 1) | (j % CELL == 0) | (j % CELL == CELL - 1)
    srgb[border] = 0.0
    return decode(srgb, "srgb")


def main() -> int:
    write_image(OUT, uv_grid())
    print(f"{OUT}: {W} x {H}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
