"""Oracles the filter tests share, written independently of the kernels."""

import numpy as np


def wrapped(i, n, wrap):
    """Texel indices i (numpy integers) of a level n texels across, wrapped by numpy (GL 4.6
    table 8.20): the oracle for the kernels' `wrap_index`; -1 is the border colour."""
    if wrap == "repeat":
        return i % n
    if wrap == "mirror":
        k = i % (2 * n)
        return np.where(k < n, k, 2 * n - 1 - k)
    if wrap == "clamp":
        return np.clip(i, 0, n - 1)
    return np.where((i >= 0) & (i < n), i, -1)
