"""`Frame`: what every method makes of a scene (`aliasing.render.render` is the one way to make one)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from aliasing.raster import Fragments

__all__ = ["Frame"]


@dataclass(frozen=True, eq=False)
class Frame:
    """A rendered frame: linear-light RGB (H, W, 3) float64, the fragments it came from and the
    wall time of each stage in seconds.

    ``filter`` is the method's name (a filter, "reference" or a peer such as "gl:trilinear");
    ``fragments`` are this project's rasterization of the scene, whose ``mask`` the metrics
    compare on, also for a peer's frame; ``alignment`` is a peer's check against this project's
    own bilinear frame of the scene (`aliasing.alignment.Alignment`), None for our own methods.
    """

    image: np.ndarray
    fragments: Fragments
    filter: str
    timings: dict = field(default_factory=dict)
    counters: dict = field(default_factory=dict)
    plan: object = None
    diagnostics: dict = field(default_factory=dict)
    alignment: object = None

    @property
    def method(self) -> str:
        return self.filter

    @property
    def mask(self) -> np.ndarray:
        return self.fragments.mask
