"""The limits on what the toolkit accepts, in one place.

Scene files, study files, textures and meshes are validated against these at the edge
(`aliasing.scene`, `aliasing.study.spec`, `aliasing.texture`, `aliasing.geometry`); the kernels
bound their own work by the per-pixel budgets below. Each limit says why it is where it is.
Nothing here imports from the rest of the package.
"""

from __future__ import annotations

import os

__all__ = [
    "MAX_RESOLUTION", "MAX_TEXTURE_SIDE", "MAX_CHECKER_SIDE", "MAX_CHECKS", "MAX_SUBDIVISIONS", "MAX_SEGMENTS", "MAX_TRIANGLES",
    "BYTES_PER_TRIANGLE", "MAX_COORD", "MIN_LENGTH", "MAX_FAR_NEAR", "MAX_UV", "MAX_COLOUR", "MAX_REPEATS",
    "MAX_STUDY_AXIS", "MAX_STUDY_RESOLUTION", "MAX_STUDY_SUBDIVISIONS", "STUDY_CELL_LIMIT", "STUDY_HARD_LIMIT", "MAX_REFERENCE_SAMPLES",
    "REFERENCE_PIXEL_WORK", "available_memory", "check_memory",
]

#: Largest image side: beyond this a frame's buffers would not fit in memory anyway.
MAX_RESOLUTION = 16384
#: Largest texture side read from a file.
MAX_TEXTURE_SIDE = 32768
#: Largest side of a procedural checker texture in a scene file.
MAX_CHECKER_SIDE = 16384
#: Checks per axis of a checker texture (the reference holds an n_v x n_u table of cells: 400 MB).
MAX_CHECKS = 4096
#: Quads per side of a checker plane or grid (8M triangles).
MAX_SUBDIVISIONS = 2048
#: Segments of a cylinder, sphere or cube side (a parameter's own range; the triangle total below
#: bounds their product).
MAX_SEGMENTS = 4096
#: Triangles in one scene: about 1.3 GiB of mesh and raster set-up at `BYTES_PER_TRIANGLE`.
MAX_TRIANGLES = 1 << 23
#: Bytes per triangle a mesh and its raster set-up take at most (positions, uv, indices, the
#: per-triangle edge functions and projective map, transformed copies).
BYTES_PER_TRIANGLE = 160
#: Largest world coordinate, size or distance (a float32 depth buffer and float64 projective maps
#: keep ~7 and ~15 digits: beyond 1e6 x 1e-6 the maps lose every digit).
MAX_COORD = 1e6
#: Smallest world size or distance.
MIN_LENGTH = 1e-6
#: Largest far / near ratio (z' = n + f - f n / z keeps its order in float32 to about 1e7).
MAX_FAR_NEAR = 1e7
#: Largest |uv| of a vertex and largest texture repeats (float64 uv keep a texel's fraction to 1e6).
MAX_UV = 1e6
MAX_REPEATS = 1e6
#: Largest |colour| of a checker colour, a background or a border (float32 EXR holds 3.4e38;
#: averaging and squaring in metrics must not overflow float64 either).
MAX_COLOUR = 1e6
#: Values per study axis, largest study resolution and subdivisions.
MAX_STUDY_AXIS = 10_000
MAX_STUDY_RESOLUTION = 8192
MAX_STUDY_SUBDIVISIONS = 1024
#: A study with more cells than this is refused unless ``--yes`` is given.
STUDY_CELL_LIMIT = 20_000
#: No study holds more cells than this, ``--yes`` or not (its scenario list would not fit in memory).
STUDY_HARD_LIMIT = 2_000_000
#: Largest ``--samples`` of the reference.
MAX_REFERENCE_SAMPLES = 1024
#: Cell crossings and point samples the reference spends on one pixel at most: past it a
#: sub-scanline is point sampled with fewer samples. An 8 x 8 frame with every pixel at the
#: limit (a plane of 1e6 repeats filling a 120-degree view) took 8 s, ~30 ns a unit, on the
#: 2-core machine in a slow phase.
REFERENCE_PIXEL_WORK = 1 << 22


def available_memory() -> int:
    """Bytes of physical memory available now (Linux /proc/meminfo, else sysconf)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")


def check_memory(need: int, what: str, fix: str, fraction: float = 0.8) -> str | None:
    """A message when ``need`` bytes exceed ``fraction`` of the available memory, else None."""
    have = available_memory()
    if need > fraction * have:
        return f"{what} needs about {need / 2**30:.1f} GiB but only {have / 2**30:.1f} GiB of memory is available; {fix}"
    return None
