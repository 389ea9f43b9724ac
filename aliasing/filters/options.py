"""`FilterOptions`: the small frozen set of knobs every filter accepts."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

from aliasing.errors import FilterError, suggest

__all__ = ["FilterOptions", "LOD_RULES", "DERIVATIVE_SOURCES"]

LOD_RULES = ("gl", "major", "vulkan")
#: Largest anisotropy honoured: probes and EWA work grow linearly with it.
MAX_ANISO = 1024.0
DERIVATIVE_SOURCES = ("exact", "quad")
#: Largest N of the supersample filter (N^2 lookups per pixel: 4096 at 64).
MAX_SUPERSAMPLE = 64


@dataclass(frozen=True)
class FilterOptions:
    """Options shared by the filters (pbrt-v4 ``MIPMapFilterOptions`` in spirit).

    Parameters
    ----------
    lod_bias : float
        Added to the level of detail lambda before clamping (GL ``TEXTURE_LOD_BIAS``).
    min_lod, max_lod : float
        Clamp of lambda (GL ``TEXTURE_MIN_LOD`` / ``TEXTURE_MAX_LOD``); max_lod is further clamped to
        the pyramid's coarsest level.
    max_aniso : float
        Largest anisotropy ratio honoured by anisotropic filters (GL ``MAX_TEXTURE_MAX_ANISOTROPY``).
    lod_rule : {"gl", "major", "vulkan"}
        How the footprint's scale rho is taken from the Jacobian.
    derivatives : {"exact", "quad"}
        The analytic Jacobian, or 2 x 2 quad finite differences as GPUs compute them. Honoured by
        the renderer, which computes the Jacobian; ``sample`` filters the Jacobian it is given.
    linear_light : bool
        Pyramids average linear light (True, correct) or the encoded values (False, the ablation).
    supersample : int
        N of the ``supersample`` filter: N x N stratified bilinear lookups per pixel (1 to
        ``MAX_SUPERSAMPLE``).

    Filters that ignore the footprint (point, bilinear) accept and ignore these.
    """

    lod_bias: float = 0.0
    min_lod: float = 0.0
    max_lod: float = 1000.0
    max_aniso: float = 16.0
    lod_rule: str = "gl"
    derivatives: str = "exact"
    linear_light: bool = True
    supersample: int = 4

    def __post_init__(self):
        for name in ("lod_bias", "min_lod", "max_lod", "max_aniso"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v):
                raise FilterError(f"filter option {name} must be a number, got {v!r}")
            object.__setattr__(self, name, float(v))
        if self.min_lod > self.max_lod:
            raise FilterError(f"filter option min_lod ({self.min_lod}) must be <= max_lod ({self.max_lod})")
        if not 1.0 <= self.max_aniso <= MAX_ANISO:
            raise FilterError(f"filter option max_aniso must be in [1, {MAX_ANISO:g}] (GPUs offer 16), got {self.max_aniso}")
        if isinstance(self.supersample, bool) or not isinstance(self.supersample, int) or not 1 <= self.supersample <= MAX_SUPERSAMPLE:
            raise FilterError(f"filter option supersample must be a whole number of lookups per pixel side in [1, {MAX_SUPERSAMPLE}], "
                              f"got {self.supersample!r}")
        if not isinstance(self.linear_light, bool):
            raise FilterError(f"filter option linear_light must be true or false, got {self.linear_light!r}")
        if self.lod_rule not in LOD_RULES:
            raise FilterError(f"filter option lod_rule must be one of {', '.join(LOD_RULES)}, got {self.lod_rule!r}{suggest(self.lod_rule, LOD_RULES)}")
        if self.derivatives not in DERIVATIVE_SOURCES:
            raise FilterError(
                f"filter option derivatives must be one of {', '.join(DERIVATIVE_SOURCES)}, got {self.derivatives!r}{suggest(self.derivatives, DERIVATIVE_SOURCES)}"
            )

    @classmethod
    def from_mapping(cls, values: dict, where: str = "filter options") -> "FilterOptions":
        """Options from a scene or study table; unknown keys are refused with a did-you-mean."""
        names = [f.name for f in fields(cls)]
        for key in values:
            if key not in names:
                raise FilterError(f"{where}: unknown option {key!r}{suggest(key, names)}; valid options: {', '.join(names)}")
        return cls(**values)

    def __str__(self) -> str:
        return "FilterOptions(" + ", ".join(f"{k}={v}" for k, v in asdict(self).items()) + ")"
