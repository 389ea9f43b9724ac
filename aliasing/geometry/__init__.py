"""Triangle meshes and primitives."""

from aliasing.geometry import mappings
from aliasing.geometry.mesh import Mesh
from aliasing.geometry.primitives import checker_plane, grid, plane

__all__ = ["Mesh", "grid", "plane", "checker_plane", "mappings"]
