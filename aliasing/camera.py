"""Pinhole and orthographic cameras: look-at frame, projection and depth.

Conventions (docs/texture-mapping.md): camera space looks down +z with x to the right and y up; a point is in
front of the camera when z > 0. The perspective projection is x' = h x / z, y' = h y / z
with the focal length h = (H / 2) / tan(fov_y / 2) in pixels; pixel column c = W/2 + x' and row
r = H/2 - y'. Pixel (c, r) covers [c, c+1) x [r, r+1) and its centre is (c + 0.5, r + 0.5). The depth
buffer stores z' = n + f - f n / z (n at the near plane, f at the far plane, smaller is nearer).

References
----------
.. [1] P. Heckbert, "Fundamentals of Texture Mapping and Image Warping", M.S. thesis, UC Berkeley, 1989
   (perspective mappings); the depth mapping is the OpenGL perspective projection's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from aliasing.errors import CameraError
from aliasing.limits import MAX_COORD, MAX_FAR_NEAR, MAX_RESOLUTION, MIN_LENGTH, available_memory

__all__ = ["Camera", "PROJECTIONS", "depth_from_z", "check_frame_memory"]

PROJECTIONS = ("perspective", "orthographic")

#: Bytes per pixel of a frame's buffers at most (depth, ids, uv, Jacobian, barycentrics, camera z,
#: the image and the gather/scatter copies): what `check_frame_memory` budgets for.
BYTES_PER_PIXEL = 160


def check_frame_memory(width: int, height: int, what: str = "camera.resolution") -> None:
    """Refuse, before allocating, a frame whose buffers would not fit in the available memory."""
    need = width * height * BYTES_PER_PIXEL
    have = available_memory()
    if need > 0.8 * have:
        raise CameraError(
            f"{what} {width}x{height} needs about {need / 2**30:.1f} GiB of frame buffers but only {have / 2**30:.1f} GiB "
            f"of memory is available; lower {what}"
        )


@njit(cache=True)
def depth_from_z(z, near, far):
    """Depth-buffer value z' = n + f - f n / z (docs/texture-mapping.md), for camera-space depth z > 0.

    z' equals n at z = n and f at z = f and grows monotonically with z, so smaller is nearer.
    Compiled, so the rasterizer kernel calls this very function; works on scalars and arrays.

    References
    ----------
    .. [1] The OpenGL 4.6 core specification's perspective projection; docs/texture-mapping.md.
    """
    return near + far - far * near / z


def _vec3(name: str, value) -> np.ndarray:
    try:
        v = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise CameraError(f"camera.{name} must be three numbers [x, y, z], got {value!r}") from None
    if v.shape != (3,):
        raise CameraError(f"camera.{name} must be three numbers [x, y, z], got {value!r}")
    if not np.all(np.isfinite(v)):
        raise CameraError(f"camera.{name} must be finite, got {value!r}")
    return v


@dataclass(frozen=True)
class Camera:
    """A look-at camera with a vertical field of view (perspective) or a view height (orthographic).

    Parameters
    ----------
    position, target, up : sequence of 3 floats
        Eye point, point looked at, and the world's up direction (need not be orthogonal to the view
        direction, only not parallel to it).
    fov_y : float
        Vertical field of view in degrees, in (0, 180). Perspective only.
    width, height : int
        Image size in pixels (W columns, H rows).
    near, far : float
        Near and far distances, 0 < n < f.
    projection : {"perspective", "orthographic"}
    ortho_height : float
        Height of the view volume in world units (orthographic only).

    Examples
    --------
    >>> cam = Camera(position=(0, 0, 0), target=(0, 0, 1), width=64, height=64, fov_y=90)
    >>> cam.focal_px
    32.0000...
    """

    position: tuple = (0.0, 0.0, 0.0)
    target: tuple = (0.0, 0.0, 1.0)
    up: tuple = (0.0, 1.0, 0.0)
    fov_y: float = 60.0
    width: int = 512
    height: int = 512
    near: float = 0.01
    far: float = 1000.0
    projection: str = "perspective"
    ortho_height: float = 2.0
    _basis: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        pos = _vec3("position", self.position)
        tgt = _vec3("target", self.target)
        up = _vec3("up", self.up)
        for name in ("width", "height"):
            v = getattr(self, name)
            field_name = f"camera.{name}"
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
                raise CameraError(f"{field_name} must be a whole number of pixels, got {v!r}")
            if not 1 <= v <= MAX_RESOLUTION:
                raise CameraError(f"{field_name} must be in [1, {MAX_RESOLUTION}] pixels, got {v}")
        for name, vec in (("position", pos), ("target", tgt)):
            if np.max(np.abs(vec)) > MAX_COORD:
                raise CameraError(f"camera.{name} must be within +-{MAX_COORD:g} world units per coordinate, got {tuple(vec)}; "
                                  f"scale the scene down")
        if self.projection not in PROJECTIONS:
            raise CameraError(
                f"camera.projection must be one of {', '.join(PROJECTIONS)}, got {self.projection!r}"
            )
        for name in ("fov_y", "near", "far", "ortho_height"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.number)) or not math.isfinite(v):
                raise CameraError(f"camera.{name} must be a finite number, got {v!r}")
        if self.projection == "perspective" and not 0.0 < self.fov_y < 180.0:
            raise CameraError(f"camera.fov_y must be in (0, 180) degrees, got {self.fov_y}")
        if self.near <= 0:
            raise CameraError(f"camera.near must be > 0 (the near plane is in front of the eye), got {self.near}")
        if self.far <= self.near:
            raise CameraError(f"camera.far must be greater than camera.near ({self.near}), got {self.far}")
        if self.near < MIN_LENGTH or self.far > MAX_COORD * 1e3:
            raise CameraError(f"camera.near must be >= {MIN_LENGTH:g} and camera.far <= {MAX_COORD * 1e3:g}, got near {self.near}, "
                              f"far {self.far}")
        if self.far / self.near > MAX_FAR_NEAR:
            raise CameraError(f"camera.far / camera.near must be at most {MAX_FAR_NEAR:g} (depth precision), got {self.far / self.near:.3g}; "
                              f"raise near or lower far")
        if self.ortho_height <= 0:
            raise CameraError(f"camera.ortho_height must be > 0 world units, got {self.ortho_height}")
        forward = tgt - pos
        norm = np.linalg.norm(forward)
        if not norm > MIN_LENGTH * max(1.0, float(np.max(np.abs(pos)))) or np.linalg.norm(up) == 0:
            if np.linalg.norm(up) == 0:
                raise CameraError("camera.up must not be [0, 0, 0]; give a direction such as [0, 1, 0]")
            raise CameraError("camera.target must differ from camera.position (no view direction); move the target away from the eye")
        forward = forward / norm
        right = np.cross(forward, up)
        rn = np.linalg.norm(right)
        if rn < 1e-12 * max(np.linalg.norm(up), 1e-300):
            raise CameraError("camera.up must not be parallel to the view direction; pick another up vector")
        right = right / rn
        cam_up = np.cross(right, forward)
        # Rows: camera x (right), y (up), z (forward) in world coordinates.
        object.__setattr__(self, "_basis", np.stack([right, cam_up, forward]))
        object.__setattr__(self, "position", tuple(float(x) for x in pos))
        object.__setattr__(self, "target", tuple(float(x) for x in tgt))
        object.__setattr__(self, "up", tuple(float(x) for x in up))

    # -- frame -----------------------------------------------------------------------------
    @property
    def right(self) -> np.ndarray:
        """Camera x axis in world coordinates."""
        return self._basis[0].copy()

    @property
    def true_up(self) -> np.ndarray:
        """Camera y axis in world coordinates (``up`` made orthogonal to the view direction)."""
        return self._basis[1].copy()

    @property
    def forward(self) -> np.ndarray:
        """Camera z axis (view direction) in world coordinates."""
        return self._basis[2].copy()

    @property
    def focal_px(self) -> float:
        """Focal length h = (H/2) / tan(fov_y/2) in pixels (perspective)."""
        return (self.height / 2.0) / math.tan(math.radians(self.fov_y) / 2.0)

    @property
    def ortho_scale(self) -> float:
        """Pixels per world unit of the orthographic camera, H / ortho_height."""
        return self.height / self.ortho_height

    @property
    def is_perspective(self) -> bool:
        return self.projection == "perspective"

    def to_camera(self, points) -> np.ndarray:
        """World points (N, 3) to camera space (N, 3): x right, y up, z forward."""
        p = np.asarray(points, dtype=np.float64)
        return (p - np.asarray(self.position)) @ self._basis.T

    def to_world(self, points) -> np.ndarray:
        """Camera-space points (N, 3) back to world space."""
        p = np.asarray(points, dtype=np.float64)
        return p @ self._basis + np.asarray(self.position)

    # -- projection ------------------------------------------------------------------------
    def project(self, cam_points) -> np.ndarray:
        """Camera-space points (N, 3) with z > 0 to pixel coordinates (N, 2) as (column, row).

        Perspective: x' = h x / z, y' = h y / z (docs/texture-mapping.md); orthographic: x' = s x, y' = s y with
        s = H / ortho_height. Then c = W/2 + x', r = H/2 - y'.
        """
        p = np.asarray(cam_points, dtype=np.float64)
        if self.is_perspective:
            h = self.focal_px
            xp = h * p[..., 0] / p[..., 2]
            yp = h * p[..., 1] / p[..., 2]
        else:
            s = self.ortho_scale
            xp = s * p[..., 0]
            yp = s * p[..., 1]
        return np.stack([self.width / 2.0 + xp, self.height / 2.0 - yp], axis=-1)

    def depth(self, z):
        """Depth-buffer value z' = n + f - f n / z for camera-space depth z (see `depth_from_z`)."""
        return depth_from_z(np.asarray(z, dtype=np.float64), self.near, self.far)

    def pixel_ray(self, col, row):
        """Camera-space direction through pixel position (col, row) (not normalised, z = 1 for
        perspective) and its origin; for the orthographic camera the direction is +z and the origin
        moves. Returns ``(origin, direction)`` arrays of shape (..., 3)."""
        col = np.asarray(col, dtype=np.float64)
        row = np.asarray(row, dtype=np.float64)
        xp = col - self.width / 2.0
        yp = self.height / 2.0 - row
        if self.is_perspective:
            h = self.focal_px
            d = np.stack([xp / h, yp / h, np.ones_like(xp)], axis=-1)
            o = np.zeros_like(d)
        else:
            s = self.ortho_scale
            o = np.stack([xp / s, yp / s, np.zeros_like(xp)], axis=-1)
            d = np.zeros_like(o)
            d[..., 2] = 1.0
        return o, d

    def clip_planes(self, guard_px: float) -> np.ndarray:
        """Camera-space half-spaces a.x + b.y + c.z + d >= 0 a triangle is clipped against.

        The near plane z >= n, and a guard band |x'|, |y'| <= guard_px pixels around the image
        centre, which keeps projected coordinates bounded without ever touching visible pixels.
        """
        n = self.near
        planes = [[0.0, 0.0, 1.0, -n]]
        if self.is_perspective:
            h = self.focal_px
            planes += [[-h, 0, guard_px, 0], [h, 0, guard_px, 0], [0, -h, guard_px, 0], [0, h, guard_px, 0]]
        else:
            s = self.ortho_scale
            planes += [[-s, 0, 0, guard_px], [s, 0, 0, guard_px], [0, -s, 0, guard_px], [0, s, 0, guard_px]]
        return np.asarray(planes, dtype=np.float64)
