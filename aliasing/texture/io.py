"""Reading and writing images through OpenImageIO (PNG, EXR, TIFF, JPEG, ...), atomically."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import OpenImageIO as oiio

from aliasing.atomic import atomic_path
from aliasing.errors import TextureError
from aliasing.texture.colour_space import encode
from aliasing.texture.texture import Texture

__all__ = ["read_texture", "read_image", "write_image", "FLOAT_FORMATS"]

#: Extensions written as linear-light floating point; everything else is sRGB-encoded integers.
FLOAT_FORMATS = (".exr", ".hdr")


def read_image(path) -> tuple[np.ndarray, str]:
    """Pixels (H, W, C) float32 and the encoding OpenImageIO reports ("srgb" or "linear")."""
    p = Path(path)
    if not p.exists():
        raise TextureError(f"texture file {str(p)!r} does not exist; check the path (relative paths are relative to the scene or study file)")
    if p.is_dir():
        raise TextureError(f"texture file {str(p)!r} is a directory; give an image file")
    if p.stat().st_size == 0:
        raise TextureError(f"texture file {str(p)!r} is empty; give a valid PNG, EXR or TIFF image")
    inp = oiio.ImageInput.open(str(p))
    if inp is None:
        raise TextureError(f"cannot read texture file {str(p)!r} as an image: {oiio.geterror() or 'unknown format'}")
    try:
        spec = inp.spec()
        pixels = inp.read_image(0, 0, 0, spec.nchannels, oiio.FLOAT)
        err = inp.geterror()
    finally:
        inp.close()
    if pixels is None or err:
        raise TextureError(f"texture file {str(p)!r} is truncated or corrupt: {err or 'no pixels'}")
    space = spec.get_string_attribute("oiio:ColorSpace", "").lower()
    fmt = str(spec.format)
    if "srgb" in space:
        encoding = "srgb"
    elif space or fmt in ("float", "half", "double"):
        encoding = "linear"
    else:
        encoding = "srgb"  # 8/16-bit images without a declared colour space are display-encoded
    arr = np.asarray(pixels, dtype=np.float32)
    if arr.ndim == 2:
        arr = arr[:, :, None]
    return arr, encoding


def read_texture(path, *, encoding: str | None = None, wrap: str = "repeat", border=(0.0, 0.0, 0.0, 0.0)) -> Texture:
    """Read an image file as a `Texture`; ``encoding`` overrides what the file declares."""
    arr, found = read_image(path)
    return Texture(arr, encoding=encoding or found, wrap=wrap, border=border)


def write_image(path, linear: np.ndarray) -> Path:
    """Write a linear-light image (H, W[, C]) atomically (a temporary file, then a rename).

    EXR/HDR files store linear float32; other formats (PNG, TIFF, JPEG) store the sRGB encoding,
    8-bit (16-bit for TIFF), rounded to nearest.
    """
    p = Path(path)
    a = np.asarray(linear, dtype=np.float64)
    if a.ndim == 2:
        a = a[:, :, None]
    if a.ndim != 3 or not 1 <= a.shape[2] <= 4:
        raise TextureError(f"an image to write must be (H, W) or (H, W, C) with C in 1..4, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise TextureError(f"refusing to write {str(p)!r}: the image holds NaN or inf pixels")
    if not p.parent.exists():
        raise TextureError(f"output folder {str(p.parent)!r} does not exist; create it first")
    ext = p.suffix.lower()
    h, w, c = a.shape
    if ext in FLOAT_FORMATS:
        pixels, fmt, space = a.astype(np.float32), oiio.FLOAT, "lin_rec709"
    else:
        enc = encode(np.clip(a, 0.0, 1.0), "srgb")
        if ext in (".tif", ".tiff"):
            pixels, fmt = np.round(enc * 65535).astype(np.uint16), oiio.UINT16
        else:
            pixels, fmt = np.round(enc * 255).astype(np.uint8), oiio.UINT8
        space = "sRGB"
    spec = oiio.ImageSpec(w, h, c, fmt)
    spec.attribute("oiio:ColorSpace", space)
    with atomic_path(p) as tmp:
        out = oiio.ImageOutput.create(tmp)
        if out is None:
            raise TextureError(f"OpenImageIO cannot write {ext!r} files: {oiio.geterror()}; use .png, .exr or .tif")
        ok = out.open(tmp, spec) and out.write_image(pixels)
        err = out.geterror()
        out.close()
        if not ok:
            raise TextureError(f"writing {str(p)!r} failed: {err}")
    return p
