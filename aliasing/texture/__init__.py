"""Textures: images with an encoding and a wrap mode, checkerboards, image I/O."""

from aliasing.texture.checker import CheckerSpec, checker_value, checkerboard
from aliasing.texture.images import BUNDLED_IMAGES, bundled_image
from aliasing.texture.io import read_image, read_texture, write_image
from aliasing.texture.texture import Texture
from aliasing.texture.wrap import WRAP_MODES

__all__ = ["Texture", "checkerboard", "checker_value", "CheckerSpec", "read_texture", "read_image", "write_image", "WRAP_MODES",
           "BUNDLED_IMAGES", "bundled_image"]
