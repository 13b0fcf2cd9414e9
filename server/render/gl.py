"""Draw list -> pixels, with moderngl on a headless EGL context.

:class:`GLRenderer` owns one moderngl standalone context and must only be used
from the thread that created it (``service.py`` runs it on its render thread).
It keeps everything that can be reused between frames: the compiled shader,
one vertex array per mesh, and framebuffers per image size, so a frame costs a
clear, a handful of draw calls, an optional MSAA resolve and one read-back
into a caller's buffer.

Depth follows the course: its ``makeProjection`` (near z = -0.1, far z = -50)
puts the near plane at depth +1 and the far one at -1, so nearer is *greater*:
``glDepthFunc(GL_GREATER)`` with the depth buffer cleared to 0.
"""

from __future__ import annotations

import ctypes
import ctypes.util
from collections import OrderedDict

import numpy as np

from . import meshes
from .drawlist import CUBE_SIZE, Frame

from quat_core import scene as _scene

#: What to install when EGL (or Mesa's software rasterizer behind it) is missing.
EGL_PACKAGES = "apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri"

MSAA_SAMPLES = 4

VERTEX_SHADER = """
#version 330
// The course's basic-gl3.vshader: object coordinates to eye coordinates by the
// modelview matrix E^-1 O, normals by the normal matrix, then the projection.
uniform mat4 uProjMatrix;
uniform mat4 uModelViewMatrix;
uniform mat3 uNormalMatrix;
in vec3 aPosition;
in vec3 aNormal;
in vec3 aColor;
out vec3 vNormal;
out vec3 vPosition;
out vec3 vColor;
void main() {
    vNormal = uNormalMatrix * aNormal;
    vec4 p = uModelViewMatrix * vec4(aPosition, 1.0);
    vPosition = p.xyz;
    vColor = aColor;
    gl_Position = uProjMatrix * p;
}
"""

FRAGMENT_SHADER = """
#version 330
// Per-pixel diffuse + specular from two point lights, in eye coordinates
// (the eye sits at the origin, so the direction to it is -position).
uniform vec3 uLight;
uniform vec3 uLight2;
uniform vec3 uColor;
uniform bool uSolid;
in vec3 vNormal;
in vec3 vPosition;
in vec3 vColor;
out vec4 fragColor;

// x^64 by six squarings: the same number as pow(x, 64.0), about 20% faster a frame
// on llvmpipe, whose pow is exp2(64 log2 x).
float pow64(float x) {
    x *= x; x *= x; x *= x; x *= x; x *= x;
    return x * x;
}

// (diffuse, specular) of one light: max(0, n.l) and (n.h)^64, h the half vector.
vec2 reflectance(vec3 n, vec3 toEye, vec3 light) {
    vec3 toLight = normalize(light - vPosition);
    vec3 h = normalize(toLight + toEye);
    return vec2(max(0.0, dot(n, toLight)), pow64(max(0.0, dot(n, h))));
}

void main() {
    vec3 colour = uColor * vColor;
    if (uSolid) {
        fragColor = vec4(colour, 1.0);
        return;
    }
    // A squashed (singular) matrix can leave a zero normal: light it as if it faced the eye.
    float len = length(vNormal);
    vec3 n = len > 1e-12 ? vNormal / len : vec3(0.0, 0.0, 1.0);
    vec3 toEye = normalize(-vPosition);
    vec2 r = reflectance(n, toEye, uLight) + reflectance(n, toEye, uLight2);
    fragColor = vec4(colour * (0.08 + 0.9 * r.x) + vec3(0.35) * r.y, 1.0);
}
"""


class _GilFree:
    """``glFinish`` and the MSAA resolve blit called through ctypes, which lets go of the GIL.

    moderngl (5.x) holds the GIL in every call, so its ``ctx.finish()``, ``read()`` and
    ``copy_framebuffer()`` freeze every Python thread, the event loop included, while
    llvmpipe rasterizes or resolves (a millisecond or several per frame). The same GL
    functions through ctypes pointers (from ``eglGetProcAddress``: those of this context's
    driver) wait with the GIL released. ``None`` attributes where the library cannot be
    found: the renderer then uses moderngl's own calls.
    """

    READ_FRAMEBUFFER, DRAW_FRAMEBUFFER, FRAMEBUFFER = 0x8CA8, 0x8CA9, 0x8D40
    COLOR_BUFFER_BIT, NEAREST = 0x4000, 0x2600

    def __init__(self):
        self.finish = self.bind_framebuffer = self.blit_framebuffer = None
        try:
            egl = ctypes.CDLL(ctypes.util.find_library("EGL") or "libEGL.so.1")
            egl.eglGetProcAddress.restype = ctypes.c_void_p
            egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
            pointers = [egl.eglGetProcAddress(name) for name in
                        (b"glFinish", b"glBindFramebuffer", b"glBlitFramebuffer")]
        except (OSError, AttributeError):
            return
        if not all(pointers):
            return
        u, i = ctypes.c_uint, ctypes.c_int
        self.finish = ctypes.CFUNCTYPE(None)(pointers[0])
        self.bind_framebuffer = ctypes.CFUNCTYPE(None, u, u)(pointers[1])
        self.blit_framebuffer = ctypes.CFUNCTYPE(None, i, i, i, i, i, i, i, i, u, u)(pointers[2])

    def resolve(self, dst, src, width: int, height: int, bound) -> None:
        """Blit the multisampled ``src`` into ``dst`` (the MSAA resolve), then rebind ``bound``,
        the framebuffer moderngl believes is bound, so its own state stays true."""
        self.bind_framebuffer(self.READ_FRAMEBUFFER, src.glo)
        self.bind_framebuffer(self.DRAW_FRAMEBUFFER, dst.glo)
        self.blit_framebuffer(0, 0, width, height, 0, 0, width, height, self.COLOR_BUFFER_BIT, self.NEAREST)
        self.bind_framebuffer(self.FRAMEBUFFER, bound.glo)


def _gl_matrix(m) -> bytes:
    """Row-major numpy matrix -> the column-major float32 bytes GLSL expects."""
    return np.ascontiguousarray(np.asarray(m, dtype="f4").T).tobytes()


class GLRenderer:
    """One EGL context, its meshes and framebuffers. Not thread-safe: one thread only."""

    #: Framebuffer sets kept per size, least recently used dropped first; at most this many
    #: sizes and this many bytes (a 2048 x 2048 4x-MSAA set alone takes 160 MB).
    FRAMEBUFFER_CACHE = 6
    FRAMEBUFFER_BUDGET_BYTES = 256 * 1024 * 1024

    def __init__(self):
        import moderngl  # imported here: a server without GL never loads it

        self.ctx = moderngl.create_standalone_context(backend="egl")
        self._moderngl = moderngl
        self.renderer_name = self.ctx.info.get("GL_RENDERER", "?")
        self.max_samples = min(MSAA_SAMPLES, self.ctx.max_samples)
        self.program = self.ctx.program(vertex_shader=VERTEX_SHADER, fragment_shader=FRAGMENT_SHADER)
        self._u = {name: self.program[name] for name in
                   ("uProjMatrix", "uModelViewMatrix", "uNormalMatrix", "uLight", "uLight2", "uColor", "uSolid")}
        self.meshes = {}
        for name, data, mode in (
            ("cube", meshes.cube(CUBE_SIZE), moderngl.TRIANGLES),
            ("face_cube", meshes.face_cube(), moderngl.TRIANGLES),
            ("ground", meshes.ground(_scene.GROUND_Y, _scene.GROUND_HALF_SIZE), moderngl.TRIANGLES),
            ("cube_edges", meshes.cube_edges(), moderngl.LINES),
            ("sphere", meshes.wire_sphere(), moderngl.LINES),
        ):
            vbo = self.ctx.buffer(data.tobytes())
            vao = self.ctx.vertex_array(self.program, [(vbo, "3f 3f 3f", "aPosition", "aNormal", "aColor")])
            self.meshes[name] = (vao, mode)
        self._framebuffers: OrderedDict = OrderedDict()
        #: Multisampled targets cleared ahead of time (size key -> clear colour), and the one
        #: drawn into last, which :meth:`preclear` clears next (see there).
        self._clean: dict = {}
        self._dirty = None
        self._gil_free = _GilFree()
        #: Wait for the rasterizer (without the GIL where possible).
        self.finish = self._gil_free.finish or self.ctx.finish

    def _key(self, width: int, height: int, msaa: bool) -> tuple:
        return (width, height, self.max_samples if msaa and self.max_samples > 1 else 0)

    def _targets(self, key: tuple):
        """(draw target, read target) for a :meth:`_key`: a multisampled one resolved into a plain one."""
        width, height, samples = key
        hit = self._framebuffers.get(key)
        if hit is not None:
            self._framebuffers.move_to_end(key)
            return hit
        ctx = self.ctx
        plain = ctx.framebuffer(color_attachments=[ctx.renderbuffer((width, height))],
                                depth_attachment=ctx.depth_renderbuffer((width, height)))
        if samples:
            multi = ctx.framebuffer(color_attachments=[ctx.renderbuffer((width, height), samples=samples)],
                                    depth_attachment=ctx.depth_renderbuffer((width, height), samples=samples))
            hit = (multi, plain)
        else:
            hit = (plain, plain)
        self._framebuffers[key] = hit
        while len(self._framebuffers) > 1 and (len(self._framebuffers) > self.FRAMEBUFFER_CACHE or sum(
                w * h * 8 * (1 + s) for w, h, s in self._framebuffers) > self.FRAMEBUFFER_BUDGET_BYTES):
            old, fbos = self._framebuffers.popitem(last=False)
            self._clean.pop(old, None)
            if self._dirty is not None and self._dirty[0] == old:
                self._dirty = None
            for fbo in set(fbos):
                for attachment in (*fbo.color_attachments, fbo.depth_attachment):
                    attachment.release()
                fbo.release()
        return hit

    def draw(self, frame: Frame, msaa: bool = True):
        """Draw a frame; returns the framebuffer holding the (resolved) picture."""
        ctx, u = self.ctx, self._u
        key = self._key(frame.width, frame.height, msaa)
        target, result = self._targets(key)
        target.use()
        target.viewport = (0, 0, frame.width, frame.height)
        if self._clean.pop(key, None) != frame.clear_colour:  # not cleared ahead of time
            target.clear(*frame.clear_colour, 1.0, depth=0.0)
        if key[2]:
            self._dirty = (key, frame.clear_colour)
        ctx.enable(self._moderngl.DEPTH_TEST)
        ctx.depth_func = ">"  # the course's GL_GREATER: nearer is greater
        for view in frame.views:
            target.viewport = view.viewport
            u["uProjMatrix"].write(_gl_matrix(view.projection))
            u["uLight"].value = view.lights[0]
            u["uLight2"].value = view.lights[1]
            for d in view.draws:
                u["uModelViewMatrix"].write(_gl_matrix(d.modelview))
                u["uNormalMatrix"].write(_gl_matrix(d.normal_matrix))
                u["uColor"].value = d.colour
                u["uSolid"].value = d.shading == "solid"
                vao, mode = self.meshes[d.mesh]
                vao.render(mode)
        if target is not result:  # the MSAA resolve
            if self._gil_free.blit_framebuffer is not None:
                self._gil_free.resolve(result, target, frame.width, frame.height, bound=target)
            else:
                ctx.copy_framebuffer(result, target)
        return result

    @property
    def preclear_due(self) -> bool:
        """A multisampled target was drawn into since it was last cleared ahead of time."""
        return self._dirty is not None

    def preclear(self) -> None:
        """Clear the multisampled target drawn into last, now, so that its next frame skips
        the clear; the render thread calls it when it has nothing else to do.

        Why: llvmpipe clears a 4x-multisampled buffer sample by sample. For a 1312x986
        still that is ~20 ms of its ~34 ms (a plain buffer: 0.6 ms; bench/render.py), paid
        while the student waits for the still after releasing the mouse. Done in the idle
        time after the previous still, it is off that path (a job arriving meanwhile waits
        for it, at most one clear)."""
        if self._dirty is None:
            return
        key, colour = self._dirty
        self._dirty = None
        target, _ = self._targets(key)
        target.use()
        target.viewport = (0, 0, key[0], key[1])
        target.clear(*colour, 1.0, depth=0.0)
        self.finish()
        self._clean[key] = colour

    def read_into(self, fbo, buffer, width: int, height: int) -> None:
        """Read RGBA pixels into ``buffer`` (``4 w h`` bytes), bottom row first as GL stores them.

        RGBA, not RGB: it is the rasterizer's own layout, so no per-pixel repacking (4x faster)."""
        fbo.read_into(buffer, viewport=(0, 0, width, height), components=4, alignment=1)
        # glReadPixels waits for the rasterizer, so this is also where a lost context shows.

    def render(self, frame: Frame, buffer, msaa: bool = True) -> None:
        """Draw ``frame`` and read it back into ``buffer`` (bottom-up RGBA rows).

        The wait for the rasterizer happens in :attr:`finish`, without the GIL, so the
        event loop and the encoders run meanwhile."""
        fbo = self.draw(frame, msaa)
        self.finish()
        self.read_into(fbo, buffer, frame.width, frame.height)

    def release(self) -> None:
        try:
            self.ctx.release()
        except Exception:  # noqa: BLE001 - a lost context may not release cleanly; it is gone anyway
            pass
