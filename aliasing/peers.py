"""Peers to compare against: OpenGL through moderngl on Mesa llvmpipe (EGL, headless).

Used by the tests (agreement) and the benchmarks (time, measured in the same run). moderngl is
imported on first use, so the package itself does not depend on it (``pip install -e '.[test]'``
or ``'.[bench]'`` brings it; Mesa's EGL comes from Debian's libegl1, libegl-mesa0 and
libgl1-mesa-dri).
"""

from __future__ import annotations

import time

import numpy as np

GL_FILTERS = {"point": "NEAREST", "bilinear": "LINEAR", "mip_nearest": "LINEAR_MIPMAP_NEAREST", "trilinear": "LINEAR_MIPMAP_LINEAR"}

VERT = """
#version 330
uniform mat4 proj;
in vec3 in_pos;   // camera space: x right, y up, z forward
in vec2 in_uv;
out vec2 uv;
void main() {
    uv = in_uv;
    gl_Position = proj * vec4(in_pos.x, in_pos.y, -in_pos.z, 1.0);
}
"""
FRAG = """
#version 330
uniform sampler2D tex;
in vec2 uv;
out vec4 colour;
void main() { colour = texture(tex, uv); }
"""


def gl_projection(cam) -> np.ndarray:
    """The GL perspective matrix for the project's camera (row-major)."""
    f = cam.focal_px / (cam.height / 2.0)
    n, fa = cam.near, cam.far
    a = cam.width / cam.height
    return np.array([[f / a, 0, 0, 0], [0, f, 0, 0], [0, 0, (fa + n) / (n - fa), 2 * fa * n / (n - fa)], [0, 0, -1, 0]], dtype="f4")


class GLRenderer:
    """Renders meshes with one texture through OpenGL 3.3 on an EGL standalone context."""

    def __init__(self, width: int, height: int):
        from aliasing.components import require

        require("gl")
        import moderngl

        self.moderngl = moderngl
        self.ctx = moderngl.create_context(standalone=True, backend="egl")
        self.renderer = self.ctx.info["GL_RENDERER"]
        self.prog = self.ctx.program(vertex_shader=VERT, fragment_shader=FRAG)
        self.fbo = self.ctx.framebuffer(color_attachments=[self.ctx.texture((width, height), 4, dtype="f4")],
                                        depth_attachment=self.ctx.depth_renderbuffer((width, height)))
        self.width, self.height = width, height

    def setup(self, cam, meshes, texture, filter_name: str, max_aniso: float = 1.0):
        ctx = self.ctx
        verts = []
        for m in meshes:
            pos, uv = m.corners()
            p = cam.to_camera(pos.reshape(-1, 3))
            verts.append(np.hstack([p, uv.reshape(-1, 2)]))
        data = np.vstack(verts).astype("f4")
        self.vbo = ctx.buffer(data.tobytes())
        self.vao = ctx.vertex_array(self.prog, [(self.vbo, "3f 2f", "in_pos", "in_uv")])
        self.prog["proj"].write(gl_projection(cam).T.copy().tobytes())
        lin = texture.linear
        tex = ctx.texture((texture.width, texture.height), texture.channels, lin.tobytes(), dtype="f4")
        name = GL_FILTERS[filter_name]
        if "MIPMAP" in name:
            tex.build_mipmaps()
        tex.filter = (getattr(self.moderngl, name), self.moderngl.LINEAR if filter_name != "point" else self.moderngl.NEAREST)
        tex.repeat_x = tex.repeat_y = True
        tex.anisotropy = max_aniso
        self.tex = tex
        self.count = len(data)

    def frame(self, readback: bool = True):
        self.fbo.use()
        self.ctx.enable(self.moderngl.DEPTH_TEST)
        self.fbo.clear(0.18, 0.18, 0.18, 1.0, depth=1.0)
        self.tex.use(0)
        self.vao.render(self.moderngl.TRIANGLES, vertices=self.count)
        if readback:
            raw = self.fbo.read(components=4, dtype="f4")
            img = np.frombuffer(raw, dtype="f4").reshape(self.height, self.width, 4)[::-1, :, :3]
            return img
        self.ctx.finish()
        return None


def render_gl(scene, filter_name: str, renderer: "GLRenderer | None" = None) -> np.ndarray:
    """A scene's first texture on all its objects, drawn by OpenGL with the GL mode closest to
    ``filter_name`` (`GL_FILTERS`); returns linear RGB (H, W, 3) float32 with row 0 at the top."""
    cam = scene.camera
    gl = renderer or GLRenderer(cam.width, cam.height)
    tex = scene.textures[scene.objects[0].texture]
    gl.setup(cam, [o.mesh for o in scene.objects], tex, filter_name)
    return gl.frame()


def best_of(fn, repeats: int = 5) -> float:
    """Best wall time of ``repeats`` calls after one warm-up call, in seconds."""
    fn()
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best
