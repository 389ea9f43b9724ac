"""sRGB transfer functions, through colour-science (IEC 61966-2-1:1999)."""

from __future__ import annotations

import colour
import numpy as np

__all__ = ["ENCODINGS", "decode", "encode"]

ENCODINGS = ("linear", "srgb")


def decode(values, encoding: str) -> np.ndarray:
    """Encoded values to linear light: the sRGB EOTF for "srgb", the identity for "linear"."""
    a = np.asarray(values)
    if encoding == "linear":
        return a
    return np.asarray(colour.models.eotf_sRGB(a), dtype=a.dtype if a.dtype.kind == "f" else np.float64)


def encode(values, encoding: str) -> np.ndarray:
    """Linear light to encoded values: the inverse sRGB EOTF for "srgb", identity for "linear"."""
    a = np.asarray(values)
    if encoding == "linear":
        return a
    return np.asarray(colour.models.eotf_inverse_sRGB(np.clip(a, 0.0, None)), dtype=a.dtype if a.dtype.kind == "f" else np.float64)
