"""Reading and writing images through OpenImageIO (PNG, EXR, TIFF, JPEG, ...), atomically."""

from __future__ import annotations

import warnings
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


def _read(path) -> tuple[np.ndarray, str, int]:
    """Pixels (H, W, C) float32 of the display window, the encoding, the alpha channel (or -1)."""
    p = Path(path)
    if not p.exists():
        raise TextureError(f"texture file {str(p)!r} does not exist; check the path (relative paths are relative to the scene or study file)")
    if p.is_dir():
        raise TextureError(f"texture file {str(p)!r} is a folder, not an image (an empty path = \"\" names the scene's own folder); "
                           f"give the path of a PNG, EXR or TIFF file")
    if p.stat().st_size == 0:
        raise TextureError(f"texture file {str(p)!r} is empty; give a valid PNG, EXR or TIFF image")
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)  # colour as stored: PNG's alpha is not multiplied in
    inp = oiio.ImageInput.open(str(p), config)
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
    arr = _display_window(arr, spec, p)
    alpha = int(spec.alpha_channel)
    names = [str(n).lower() for n in spec.channelnames]
    if alpha < 0 and arr.shape[2] in (2, 4) and names and names[-1] in ("a", "alpha"):
        alpha = arr.shape[2] - 1
    return arr, encoding, alpha


def _display_window(arr: np.ndarray, spec, p: Path) -> np.ndarray:
    """The data window placed in the display window (OpenEXR's meaning of a smaller data window:
    the pixels outside it are empty, 0), with a warning saying so; a larger one is cropped."""
    x, y, w, h = spec.x, spec.y, spec.width, spec.height
    fx, fy, fw, fh = spec.full_x, spec.full_y, spec.full_width, spec.full_height
    if fw <= 0 or fh <= 0 or (x, y, w, h) == (fx, fy, fw, fh):
        return arr
    out = np.zeros((fh, fw, arr.shape[2]), dtype=np.float32)
    c0, r0, c1, r1 = max(x, fx), max(y, fy), min(x + w, fx + fw), min(y + h, fy + fh)
    if c0 < c1 and r0 < r1:
        out[r0 - fy:r1 - fy, c0 - fx:c1 - fx] = arr[r0 - y:r1 - y, c0 - x:c1 - x]
    if not (x <= fx and y <= fy and x + w >= fx + fw and y + h >= fy + fh):
        warnings.warn(f"image {str(p)!r}: its data window ({w}x{h} at {x},{y}) does not cover its display window "
                      f"({fw}x{fh} at {fx},{fy}); the pixels outside the data window are read as 0", UserWarning, stacklevel=4)
    return out


def read_image(path) -> tuple[np.ndarray, str]:
    """Pixels (H, W, C) float32 of the image's display window and the encoding OpenImageIO
    reports ("srgb" or "linear").

    Colour channels are as the file stores them: unassociated where the format stores them so
    (PNG, TIFF: OpenImageIO's ``oiio:UnassociatedAlpha`` hint, so that a white texel at alpha 0.5
    reads 1.0, not 0.5), as stored in EXR (associated by that format's rule; equal where alpha is 1).
    Alpha, if any, is kept (the last channel), never encoded. An EXR data window smaller than its
    display window is placed in it, the rest 0 (with a warning); a larger one is cropped to it.
    """
    arr, encoding, _ = _read(path)
    return arr, encoding


def read_texture(path, *, encoding: str | None = None, wrap: str = "repeat", border=(0.0, 0.0, 0.0, 0.0)) -> Texture:
    """Read an image file as a `Texture`; ``encoding`` overrides what the file declares.

    The alpha channel is dropped (RGBA -> RGB, grey + alpha -> grey): no filter or frame of the
    toolkit uses a texture's alpha (frames show its colour), and the sRGB decoding of a texture
    would wrongly apply to it. The colour channels are the file's unassociated ones (`read_image`).
    """
    arr, found, alpha = _read(path)
    if alpha >= 0 and arr.shape[2] > 1:
        arr = np.delete(arr, alpha, axis=2)
    return Texture(arr, encoding=encoding or found, wrap=wrap, border=border)


def write_image(path, linear: np.ndarray) -> Path:
    """Write a linear-light image (H, W[, C]) atomically (a temporary file, then a rename).

    EXR/HDR files store linear float32; other formats (PNG, TIFF, JPEG) store the sRGB encoding,
    8-bit (16-bit for TIFF), rounded to nearest. With 2 or 4 channels the last is alpha: stored
    as it is (not sRGB-encoded), the colour unassociated (as given; `read_image` reads it back so).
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
        if c in (2, 4):  # alpha is a fraction, not a colour: stored linear, the colour unassociated
            enc[:, :, -1] = np.clip(a[:, :, -1], 0.0, 1.0)
        if ext in (".tif", ".tiff"):
            pixels, fmt = np.round(enc * 65535).astype(np.uint16), oiio.UINT16
        else:
            pixels, fmt = np.round(enc * 255).astype(np.uint8), oiio.UINT8
        space = "sRGB"
    spec = oiio.ImageSpec(w, h, c, fmt)
    spec.attribute("oiio:ColorSpace", space)
    if c in (2, 4) and ext not in FLOAT_FORMATS:
        spec.attribute("oiio:UnassociatedAlpha", 1)  # write the colour as given, not divided by alpha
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
