"""``gl:`` methods: the scene drawn by OpenGL 3.3 through moderngl on Mesa llvmpipe (EGL, headless).

Modes (``gl:MODE``):

==========================  ====================================================  ==============
method                      GL state (min filter / mag filter, anisotropy)        ours, closest
==========================  ====================================================  ==============
``gl:nearest``              NEAREST / NEAREST                                      point
``gl:linear``               LINEAR / LINEAR                                        bilinear
``gl:linear_mipmap_nearest`` LINEAR_MIPMAP_NEAREST / LINEAR                       mip_nearest
``gl:trilinear``            LINEAR_MIPMAP_LINEAR / LINEAR                          trilinear
``gl:anisoN``, N in 2..16   LINEAR_MIPMAP_LINEAR / LINEAR, TEXTURE_MAX_ANISOTROPY N  aniso (max_aniso N)
==========================  ====================================================  ==============

The anisotropy is spelled in the name (``gl:aniso4``, ``gl:aniso16``), so a results table holds
one name per GL state; 16 is what llvmpipe (and most GPUs) offer. No `FilterOptions` field is
honoured: GL's LOD bias and clamps are left at their defaults.

Measured on Mesa 22.3.6 llvmpipe (2026-12-14, studies/peers.toml): every anisotropy from 2 to 16
gives the same frame, and that frame is blurrier than ``gl:trilinear`` even where the footprint
is isotropic (rms error 0.10 against 0.017 facing the camera; the contrast of 4-texel checks
magnified 2x drops from 0.415 to 0.366): llvmpipe's anisotropic path is not GPU-grade, which is
what the study shows, not a conversion error (its frames pass the alignment check).

Conventions, derived from `aliasing.camera` (and tested on an asymmetric scene,
tests/test_peers.py): vertices go to GL in this project's camera space (x right, y up, z forward)
with z negated (GL's eye space looks down -z, right-handed); the projection matrix has
f = h / (H/2) with h the focal length in pixels, so fov_y is the vertical field of view and the
aspect W/H divides x. GL's window x = W/2 + x' is our column c, and GL samples at pixel centres
(c + 1/2) as we do; GL's rows count from the bottom, so the read-back is flipped (row 0 at the
top). The texture is uploaded row 0 first, which makes GL's t our v (t = 0 is texture row 0) and
needs no flip; its texels are the linear-light values (float32), so GL filters linear light like
our filters do.
"""

from __future__ import annotations

import functools
import time

import numpy as np

from aliasing.errors import FilterError
from aliasing.peers.base import MethodInfo, PeerFamily, PeerImage, check_wrap, composite, integer_suffix

__all__ = ["FAMILY", "GLRenderer", "gl_projection", "MAX_ANISO"]

MAX_ANISO = 16
#: mode -> (min filter, mag filter, anisotropy, MIP levels built, our closest filter, texels per pixel)
_MODES = {"nearest": ("NEAREST", "NEAREST", 1.0, False, "point", 1.0),
          "linear": ("LINEAR", "LINEAR", 1.0, False, "bilinear", 4.0),
          "linear_mipmap_nearest": ("LINEAR_MIPMAP_NEAREST", "LINEAR", 1.0, True, "mip_nearest", 4.0),
          "trilinear": ("LINEAR_MIPMAP_LINEAR", "LINEAR", 1.0, True, "trilinear", 8.0)}
_CANONICAL = tuple(_MODES) + ("aniso2", "aniso4", "aniso8", "aniso16")
_VALID = ", ".join(f"gl:{m}" for m in _MODES) + f", gl:anisoN (N in 2..{MAX_ANISO})"

VERT = """
#version 330
uniform mat4 proj;
in vec3 in_pos;   // this project's camera space: x right, y up, z forward
in vec2 in_uv;
out vec2 uv;
void main() {
    uv = in_uv;
    gl_Position = proj * vec4(in_pos.x, in_pos.y, -in_pos.z, 1.0);   // GL's eye space looks down -z
}
"""
FRAG = """
#version 330
uniform sampler2D tex;
in vec2 uv;
out vec4 colour;
void main() { colour = vec4(texture(tex, uv).rgb, 1.0); }   // alpha 1 marks coverage
"""


def parse(mode: str) -> str:
    if mode in _MODES:
        return mode
    n = integer_suffix(mode, "aniso", 2, MAX_ANISO, f"gl:{mode}", _VALID)
    if n is not None:
        return f"aniso{n}"
    from aliasing.errors import suggest

    raise FilterError(f"unknown GL mode gl:{mode}{suggest(mode, _CANONICAL)}; valid: {_VALID}")


def _state(mode: str):
    if mode in _MODES:
        return _MODES[mode]
    n = float(mode[len("aniso"):])
    return ("LINEAR_MIPMAP_LINEAR", "LINEAR", n, True, "aniso", None)


def describe(mode: str) -> MethodInfo:
    mn, mag, aniso, mips, ours, texels = _state(mode)
    what = f"{mn}/{mag}" + (f", max anisotropy {aniso:g}" if aniso > 1 else "")
    return MethodInfo(f"gl:{mode}", summary=f"OpenGL on Mesa llvmpipe: {what} (closest to our {ours})",
                      citation="OpenGL 4.6 core, section 8.14; ARB_texture_filter_anisotropic", module=__name__,
                      storage="4/3" if mips else "1", storage_ratio=4 / 3 if mips else 1.0, cost=1.0, texels=texels,
                      compile_group="gl", family="gl", closest=ours)


def gl_projection(cam) -> np.ndarray:
    """The GL projection matrix (row-major) for the project's camera, applied to (x, y, -z, 1)."""
    n, fa = cam.near, cam.far
    a = cam.width / cam.height
    if cam.is_perspective:
        f = cam.focal_px / (cam.height / 2.0)
        return np.array([[f / a, 0, 0, 0], [0, f, 0, 0], [0, 0, (fa + n) / (n - fa), 2 * fa * n / (n - fa)], [0, 0, -1, 0]], dtype="f4")
    s = 2.0 / cam.ortho_height  # y_ndc = y' / (H/2) with y' = (H / ortho_height) y
    return np.array([[s / a, 0, 0, 0], [0, s, 0, 0], [0, 0, -2 / (fa - n), -(fa + n) / (fa - n)], [0, 0, 0, 1]], dtype="f4")


@functools.lru_cache(maxsize=1)
def _context():
    """One EGL context per process (creating one costs tens of milliseconds; it holds no scene state)."""
    from aliasing.components import require

    require("gl")
    import moderngl

    ctx = moderngl.create_context(standalone=True, backend="egl")
    return moderngl, ctx, ctx.program(vertex_shader=VERT, fragment_shader=FRAG)


class GLRenderer:
    """A scene's objects, each with its own texture, drawn by OpenGL into a W x H float32 target."""

    def __init__(self, width: int, height: int):
        self.moderngl, self.ctx, self.prog = _context()
        self.renderer = self.ctx.info["GL_RENDERER"]
        self.fbo = self.ctx.framebuffer(color_attachments=[self.ctx.texture((width, height), 4, dtype="f4")],
                                        depth_attachment=self.ctx.depth_renderbuffer((width, height)))
        self.width, self.height = width, height
        self.draws = []

    def release(self):
        for vao, vbo, tex, _ in self.draws:
            vao.release()
            vbo.release()
            tex.release()
        self.draws = []

    def setup(self, cam, meshes, textures, mode: str, method: str = "gl"):
        """Upload each mesh (in camera space) with its texture in the GL state of ``mode``."""
        mgl, ctx = self.moderngl, self.ctx
        self.release()
        mn, mag, aniso, mips, _, _ = _state(mode)
        self.prog["proj"].write(gl_projection(cam).T.copy().tobytes())
        for mesh, texture in zip(meshes, textures):
            pos, uv = mesh.corners()
            data = np.hstack([cam.to_camera(pos.reshape(-1, 3)), uv.reshape(-1, 2)]).astype("f4")
            if not len(data):
                continue
            vbo = ctx.buffer(data.tobytes())
            vao = ctx.vertex_array(self.prog, [(vbo, "3f 2f", "in_pos", "in_uv")])
            repeat = check_wrap(texture, {"repeat": True, "clamp": False}, method)
            lin = np.ascontiguousarray(texture.linear, dtype="f4")
            tex = ctx.texture((texture.width, texture.height), texture.channels, lin.tobytes(), dtype="f4")
            if texture.channels == 1:
                tex.swizzle = "RRR1"
            elif texture.channels == 2:
                tex.swizzle = "RRRG"
            if mips:
                tex.build_mipmaps()
            tex.filter = (getattr(mgl, mn), getattr(mgl, mag))
            tex.repeat_x = tex.repeat_y = repeat
            tex.anisotropy = aniso
            self.draws.append((vao, vbo, tex, len(data)))

    def frame(self, readback: bool = True, *, depth_test: bool = True, reuse: bool = False):
        """Draw; (H, W, 4) float32 with row 0 at the top (alpha 1 where covered), or None.

        ``depth_test=False``: no depth test, GL's best honest configuration for a single plane
        (our planner skips the z-buffer there too). ``reuse``: read back into memory kept
        between frames (``fbo.read_into``), as our renderer's `FrameBuffers`; the array returned
        is overwritten by the next such frame."""
        mgl = self.moderngl
        self.fbo.use()
        self.ctx.viewport = (0, 0, self.width, self.height)
        if depth_test:
            self.ctx.enable(mgl.DEPTH_TEST)
        else:
            self.ctx.disable(mgl.DEPTH_TEST)
        self.fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        for vao, _, tex, count in self.draws:
            tex.use(0)
            vao.render(mgl.TRIANGLES, vertices=count)
        if readback:
            if reuse:
                if getattr(self, "_readback", None) is None:
                    self._readback = bytearray(self.width * self.height * 16)
                self.fbo.read_into(self._readback, components=4, dtype="f4")
                raw = self._readback
            else:
                raw = self.fbo.read(components=4, dtype="f4")
            return np.frombuffer(raw, dtype="f4").reshape(self.height, self.width, 4)[::-1]
        self.ctx.finish()
        return None


def draw(scene, mode: str, fragments=None, options=None) -> PeerImage:
    cam = scene.camera
    t0 = time.perf_counter()
    gl = GLRenderer(cam.width, cam.height)
    try:
        gl.setup(cam, [o.mesh for o in scene.objects], [scene.textures[o.texture] for o in scene.objects], mode, f"gl:{mode}")
        gl.frame(readback=False)  # the first draw compiles llvmpipe's sampler code for this state
        t1 = time.perf_counter()
        rgba = gl.frame()
        t2 = time.perf_counter()
    finally:
        gl.release()
        gl.fbo.release()
    coverage = rgba[:, :, 3] > 0.5
    return PeerImage(composite(rgba[:, :, :3].astype(np.float64), coverage, scene.render.background), coverage,
                     {"setup": t1 - t0, "shade": t2 - t1})


def versions() -> dict:
    """The GL driver behind the frames (Mesa's llvmpipe of one release draws differently from another's)."""
    ctx = _context()[1]
    return {k: ctx.info[k] for k in ("GL_RENDERER", "GL_VERSION", "GL_VENDOR")}


FAMILY = PeerFamily("gl", "OpenGL 3.3 through moderngl on Mesa llvmpipe (EGL, headless)", "gl", tuple(_CANONICAL),
                    f"gl:MODE with MODE one of {_VALID}", parse, draw, describe, versions=versions)
