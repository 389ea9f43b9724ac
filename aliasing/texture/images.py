"""Real image textures: scikit-image's bundled photographs, by name.

`bundled_image` turns one of `BUNDLED_IMAGES` (``skimage.data.<name>()``, shipped inside the
scikit-image package, so no network is needed: checked for scikit-image 0.26) into a `Texture`.
The files are 8-bit display-encoded photographs, so ``encoding="srgb"`` (the default) reads them
as they were meant; ``encoding="linear"`` takes the 8-bit values as linear light instead (the
encoded-space mistake, for comparison). Any other image file is read through OpenImageIO
(`aliasing.texture.read_texture`).

=========== ========== ======== ====================================================
name        texels     channels content
=========== ========== ======== ====================================================
brick       512 x 512  1        a brick wall (regular, high-contrast mortar lines)
grass       512 x 512  1        grass (fine, irregular high-frequency detail)
gravel      512 x 512  1        gravel (stochastic texture, many scales)
text        448 x 172  1        printed text (sharp edges; not square: rows != columns)
astronaut   512 x 512  3        a portrait (colour, smooth regions and edges)
=========== ========== ======== ====================================================
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from aliasing.errors import TextureError, suggest
from aliasing.texture.texture import Texture

__all__ = ["BUNDLED_IMAGES", "bundled_image", "bundled_pixels"]

BUNDLED_IMAGES = ("brick", "grass", "gravel", "text", "astronaut")


@lru_cache(maxsize=len(BUNDLED_IMAGES))
def bundled_pixels(name: str) -> np.ndarray:
    """The stored pixels of ``skimage.data.<name>()`` (uint8, (H, W) or (H, W, 3)), read-only."""
    if name not in BUNDLED_IMAGES:
        raise TextureError(f"unknown bundled image {name!r}{suggest(name, BUNDLED_IMAGES) if isinstance(name, str) else ''}; "
                           f"valid: {', '.join(BUNDLED_IMAGES)} (or kind = \"file\" with a path for your own image)")
    import skimage.data

    try:
        a = np.asarray(getattr(skimage.data, name)())
    except Exception as e:  # noqa: BLE001 - a fetch (pooch, network) or a damaged install: say which image and why
        raise TextureError(f"scikit-image could not load its image {name!r} ({type(e).__name__}: {e}); this scikit-image may "
                           f"not bundle it: use one it bundles or kind = \"file\" with a copy of the image") from None
    a.setflags(write=False)
    return a


def bundled_image(name: str, *, encoding: str = "srgb", wrap: str = "repeat", border=(0.0, 0.0, 0.0, 0.0)) -> Texture:
    """The bundled scikit-image photograph ``name`` as a `Texture` (texel values in [0, 1],
    row 0 = v 0 = the image's top row), ``encoding`` "srgb" (default) or "linear".

    Examples
    --------
    >>> t = bundled_image("text")
    >>> (t.width, t.height, t.channels, t.encoding)
    (448, 172, 1, 'srgb')
    """
    return Texture(bundled_pixels(name), encoding=encoding, wrap=wrap, border=border)
