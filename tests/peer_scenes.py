"""Scenes the peer tests share: an asymmetric one (so that a mirror, a v-flip or a half-pixel
shift changes the picture) and the example floor."""

from __future__ import annotations

import numpy as np

from aliasing.camera import Camera
from aliasing.geometry import plane
from aliasing.scene import RenderSettings, Scene, SceneObject
from aliasing.texture import Texture


def asymmetric_texture(width=48, height=32) -> Texture:
    """A non-square texture with no symmetry: a ramp in u (red), a ramp in v (green) and 4 x 4
    texel checks (blue), so rows and columns, u and v, cannot be mixed up unseen."""
    j, i = np.mgrid[0:height, 0:width]
    arr = np.stack([(i + 0.5) / width, (j + 0.5) / height, ((i // 4 + j // 4) % 2).astype(float)], axis=-1)
    return Texture(arr.astype(np.float32), wrap="repeat")


def asymmetric_scene(width=96, height=64, *, texture=None, uv1=(2.0, 1.5)) -> Scene:
    """A tilted, rotated, off-centre rectangle on a non-square frame, seen from an off-axis eye:
    its outline has no mirror symmetry and its texture none either."""
    cam = Camera(position=(0.3, 0.4, -0.2), target=(0.0, 0.0, 3.0), up=(0.1, 1.0, 0.0), fov_y=50.0, width=width, height=height,
                 near=0.05, far=100.0)
    a, b = np.radians(35.0), np.radians(20.0)
    rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    rz = np.array([[np.cos(b), -np.sin(b), 0], [np.sin(b), np.cos(b), 0], [0, 0, 1]])
    mesh = plane(2.4, 1.6, (0.0, 0.0), uv1).transformed(rz @ rx, (0.25, -0.1, 3.0))
    tex = texture or asymmetric_texture()
    return Scene(cam, {"t": tex}, [SceneObject(mesh, "t", {"type": "mesh"})], RenderSettings(filter="bilinear", background=(0.18, 0.18, 0.18)))
