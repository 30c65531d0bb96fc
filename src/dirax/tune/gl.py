"""The GL timing harness of the tuner: variants timed as the fragment shaders they export to.

Part of `dirax.tune`, beside `timing.py` (the JAX harness). Chapter 5 compares shaders per
pixel on a GPU; here each graph is printed as a GLSL ES 3.0 shader (`backends.glsl_shader`,
the `dirax export --flavour es300` text) and drawn over a W x H float framebuffer in a
headless OpenGL context (moderngl on EGL: Mesa llvmpipe on a machine without a GPU, the same
context the export tests render with). Supersampling with n samples is the program's shader
with a loop over n fixed Gaussian offsets inside the fragment shader (`print_shader(...,
jitter=)`), so both sides of the comparison are the same kind of code.

A frame is timed like a JAX call (`timing.time_call`): after a warm-up frame, frames are
drawn in batches of doubling size until a batch takes `min_seconds`, each batch ended by
glFinish (the GL queues draws, as JAX dispatches asynchronously); the fastest of the
repeated batches, per frame. A shader compiles in tens of milliseconds (an XLA compile of
the same variant takes seconds), so a tune with this harness runs many more generations.

`harness_for` picks the harness: "gl" when a context can be made, else "jax" (the fallback);
"auto" is the default of the tuner and of `dirax smooth --timer`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from dirax.backends.glsl_shader import (
    FULLSCREEN_CORNERS,
    FULLSCREEN_VERTEX,
    JITTER_UNIFORM,
    MAX_JITTER,
    print_shader,
    uniform_values,
)
from dirax.ir.graph import Graph
from dirax.tune.timing import MIN_SECONDS, time_call
from dirax.tune.variants import TuneError

HARNESSES = ("auto", "gl", "jax")
GL_INSTALL = "apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri"
JITTER_SEED = 12  # the supersampling offsets (the JAX supersampler times with seed 12 too)


@lru_cache(maxsize=1)
def _context_or_error():
    """(context, None) or (None, why): one headless context per process, made on first use."""
    try:
        import moderngl
    except ImportError as error:
        return None, f"moderngl is not installed ({error}): pip install 'moderngl>=5.8,<6'"
    try:
        return moderngl.create_standalone_context(backend="egl"), None
    except Exception as error:  # no libEGL, no driver: the JAX harness is the fallback
        return None, f"no headless OpenGL context through EGL ({error}): {GL_INSTALL}"


def gl_context():
    """The process's headless GL context; TuneError saying what to install when there is none."""
    ctx, why = _context_or_error()
    if ctx is None:
        raise TuneError(f"the GL timer needs OpenGL: {why}; or choose the JAX timer (--timer jax)")
    return ctx


def gl_available() -> bool:
    return _context_or_error()[0] is not None


def harness_for(choice: str = "auto") -> str:
    """ "gl" or "jax" for a choice of HARNESSES ("auto": GL when a context can be made)."""
    if choice not in HARNESSES:
        raise TuneError(f"unknown timer {choice!r}; choose one of {', '.join(HARNESSES)}")
    if choice == "auto":
        return "gl" if gl_available() else "jax"
    if choice == "gl":
        gl_context()  # a clear error now, not at the first variant
    return choice


def jitter_pattern(sigma: float, n: int, seed: int = JITTER_SEED) -> np.ndarray:
    """The first n of MAX_JITTER Gaussian offsets (σ px per axis) of `seed`: (n, 2), float32
    (the pattern of the JAX supersampler, `Evaluator._supersampler`, for the same seed)."""
    if not 1 <= n <= MAX_JITTER:
        raise TuneError(f"supersampling takes 1 to {MAX_JITTER} samples, got {n}")
    rng = np.random.default_rng(seed)
    return (sigma * rng.standard_normal((MAX_JITTER, 2))).astype(np.float32)[:n]


@dataclass
class _Shader:
    program: Any  # moderngl.Program (moderngl is imported only where GL is used)
    vao: Any  # moderngl.VertexArray


class GLRenderer:
    """Draws fragment shaders over one W x H RGBA float framebuffer of the shared context."""

    def __init__(self, size: tuple[int, int]):
        self.ctx = gl_context()
        self.size = (int(size[0]), int(size[1]))
        self.texture = self.ctx.texture(self.size, 4, dtype="f4")
        self.fbo = self.ctx.framebuffer(color_attachments=[self.texture])
        self.corners = self.ctx.buffer(np.asarray(FULLSCREEN_CORNERS, dtype="f4").tobytes())

    def compile(self, fragment: str, uniforms: dict[str, object], arrays=None) -> _Shader:
        """The shader with its uniforms set; `arrays` maps uniform arrays to float32 arrays
        (written whole: moderngl's `value` reads an array of one as a scalar)."""
        program = self.ctx.program(vertex_shader=FULLSCREEN_VERTEX, fragment_shader=fragment)
        w, h = self.size
        values = {"iResolution": (float(w), float(h), 1.0), "iTime": 0.0, **uniforms}
        for name, value in values.items():
            if name in program:  # the GL drops uniforms the shader never reads
                program[name].value = value
        for name, array in (arrays or {}).items():
            if name in program:
                program[name].write(np.ascontiguousarray(array, dtype="f4").tobytes())
        vao = self.ctx.vertex_array(program, [(self.corners, "2f", "dx_corner")])
        return _Shader(program, vao)

    def draw(self, shader: _Shader) -> None:
        import moderngl

        self.fbo.use()
        shader.vao.render(moderngl.TRIANGLES)

    def read(self) -> np.ndarray:
        """The framebuffer, (H, W, 4), row 0 at the top."""
        w, h = self.size
        pixels = np.frombuffer(self.fbo.read(components=4, dtype="f4"), dtype="f4")
        return pixels.reshape(h, w, 4)[::-1].copy()

    def seconds_per_frame(self, shader: _Shader, min_seconds: float) -> float:
        """Seconds per frame, timed with glFinish after each batch (`timing.time_call`)."""
        finish = _Finish(self.ctx)

        def frame():
            self.draw(shader)
            return finish

        return time_call(frame, min_seconds)

    @staticmethod
    def release(shader: _Shader) -> None:
        shader.vao.release()
        shader.program.release()


@dataclass(frozen=True)
class _Finish:
    """What `time_call` waits on: glFinish, the end of every draw queued so far."""

    ctx: object

    def block_until_ready(self):
        self.ctx.finish()


class GLTimer:
    """Times graphs of one program as es300 shaders at `size`, the image's pixels being its
    layout (pixel centres at +0.5, as the tuner's JAX evaluation). `values` are the parameter
    values (the uniforms); `sigma` the supersampling jitter in pixels; `min_seconds` the
    shortest timed batch (`timing.time_call`)."""

    def __init__(
        self, size, values: dict[str, np.ndarray], sigma: float = 0.5, min_seconds=MIN_SECONDS
    ):
        self.renderer = GLRenderer(size)
        self.values, self.sigma, self.min_seconds = values, float(sigma), float(min_seconds)
        self.compiled: dict[tuple[int, int], _Shader] = {}  # kept: the baseline, re-timed often

    def source(self, graph: Graph, samples: int = 0) -> str:
        """The shader of `graph`; with samples = n >= 1, its n-sample supersampling."""
        jitter = jitter_pattern(self.sigma, samples) if samples else None
        return print_shader(graph, self.renderer.size, self.values, "es300", jitter=jitter)

    def _shader(self, graph: Graph, samples: int, keep: bool) -> _Shader:
        key = (id(graph), samples)
        if key in self.compiled:
            return self.compiled[key]
        arrays = {JITTER_UNIFORM: jitter_pattern(self.sigma, samples)} if samples else None
        uniforms = uniform_values(graph, self.values)
        shader = self.renderer.compile(self.source(graph, samples), uniforms, arrays)
        if keep:
            self.compiled[key] = shader
        return shader

    def seconds(self, graph: Graph, samples: int = 0, keep: bool = False) -> float:
        """Seconds per W x H frame of `graph`'s shader (its supersampling with samples >= 1).
        `keep` keeps the compiled shader for later calls with the same graph (object)."""
        shader = self._shader(graph, samples, keep)
        try:
            return self.renderer.seconds_per_frame(shader, self.min_seconds)
        finally:
            if not keep:
                GLRenderer.release(shader)

    def render(self, graph: Graph, samples: int = 0) -> np.ndarray:
        """The (H, W, 4) frame of `graph`'s shader, as displayed (clamped to [0, 1])."""
        shader = self._shader(graph, samples, keep=False)
        try:
            self.renderer.draw(shader)
            return self.renderer.read()
        finally:
            GLRenderer.release(shader)
