"""Which pixels a metric counts: the interior of the surfaces, their edges, or both.

A texture filter is judged on what it does to the texture; at a silhouette or where one object
meets another, a frame shaded at pixel centres shows a geometric (coverage) error that no texture
filter can remove. The metrics therefore count the *interior* pixels by default and report the
*edges* apart. The rule, one definition for every metric (`aliasing.metrics`) and study:

- a pixel is an **edge** pixel when any of its 8 neighbours holds another object id than it does
  (`Fragments.object_id`, -1 where no surface covers the pixel centre): covered pixels next to an
  uncovered or another object's pixel, and uncovered pixels next to a covered one;
- **interior**: covered and not an edge pixel;
- **all**: interior or edge (every pixel a surface reaches); pixels far from every surface show
  the background in every method and are counted by none of the sets.

Why 8 neighbours: the 3 x 3 block of pixel centres around a pixel encloses its square, so a
straight boundary that passes through the square leaves some of the 9 centres on each side; with
a half-plane's boundary at signed distance d from the pixel centre (unit normal n, in pixels), the
pixel is an edge pixel exactly when |d| < |n_x| + |n_y| (a neighbour centre lies across), which
holds for every pixel the boundary passes through (|d| < (|n_x| + |n_y|) / 2). Interior pixels are
therefore clean of straight silhouettes; the band is at most 3 pixels wide. Neighbours outside the
image do not count (a boundary just outside the frame is not seen), nor do edges inside one object
(a mesh's own triangles share an id: its creases and self-occlusion count as interior).
"""

from __future__ import annotations

import numpy as np

from aliasing.errors import AliasingError, suggest

__all__ = ["PIXEL_SETS", "DEFAULT_PIXEL_SET", "edge_mask", "pixel_set_mask", "check_pixel_set", "pixel_set_suffix"]

#: name -> definition (for the report and the study file's documentation).
PIXEL_SETS = {
    "interior": "covered pixels none of whose 8 neighbours shows another object or the background",
    "edges": "pixels with an 8-neighbour of another object id (either side of a silhouette or object boundary)",
    "all": "interior and edge pixels: every pixel a surface reaches",
}
#: The set a metric counts unless told otherwise (a study's unsuffixed columns).
DEFAULT_PIXEL_SET = "interior"


def check_pixel_set(name) -> str:
    """``name`` if it is a pixel set, else an `AliasingError` listing the valid ones."""
    if isinstance(name, str) and name in PIXEL_SETS:
        return name
    raise AliasingError(f"unknown pixel set {name!r}{suggest(name, PIXEL_SETS) if isinstance(name, str) else ''}; "
                        f"valid: {', '.join(PIXEL_SETS)}")


def pixel_set_suffix(name: str) -> str:
    """The suffix of a study column measured over pixel set ``name``: "" for the default set,
    "_edges" / "_all" otherwise (``rmse_edges``, ``pixels_edges``)."""
    return "" if check_pixel_set(name) == DEFAULT_PIXEL_SET else f"_{name}"


def edge_mask(object_id) -> np.ndarray:
    """bool (H, W): pixels with an 8-neighbour (inside the image) of another object id."""
    ids = np.asarray(object_id)
    if ids.ndim != 2:
        raise AliasingError(f"object_id must be an (H, W) array of object ids (-1: uncovered), got shape {ids.shape}")
    h, w = ids.shape
    edge = np.zeros((h, w), dtype=bool)
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr == 0 and dc == 0:
                continue
            r0, r1 = max(0, -dr), h - max(0, dr)
            c0, c1 = max(0, -dc), w - max(0, dc)
            if r1 <= r0 or c1 <= c0:
                continue
            edge[r0:r1, c0:c1] |= ids[r0:r1, c0:c1] != ids[r0 + dr:r1 + dr, c0 + dc:c1 + dc]
    return edge


def pixel_set_mask(object_id, name: str = DEFAULT_PIXEL_SET) -> np.ndarray:
    """bool (H, W): the pixels of set ``name`` ("interior", "edges" or "all") for a frame whose
    per-pixel object ids (-1: uncovered) are ``object_id`` (`Fragments.object_id`)."""
    check_pixel_set(name)
    ids = np.asarray(object_id)
    edge = edge_mask(ids)
    if name == "edges":
        return edge
    covered = ids >= 0
    return covered & ~edge if name == "interior" else covered | edge
