"""Peers measured in the same run as the project's code: OpenGL on Mesa llvmpipe (moderngl, EGL)."""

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


def best_of(fn, repeats: int = 5) -> float:
    """Best wall time of ``repeats`` calls after one warm-up call, in seconds."""
    fn()
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best
