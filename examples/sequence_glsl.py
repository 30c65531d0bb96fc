"""Export a fitted rope sequence as one GLSL shader driven by iTime, draw it on a real GL
(moderngl on EGL, e.g. Mesa llvmpipe) at keyframe times and half way between, and compare
each picture with the same frame rendered by JAX.

    python examples/sequence_glsl.py out/knot_a docs/images/knot_a_glsl.png

Needs a `dirax fit-sequence` output folder (see docs/sequences.md) and an EGL driver
(apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri).
"""

from __future__ import annotations

import sys
from pathlib import Path

import moderngl
import numpy as np
from PIL import Image

from dirax.backends.glsl_shader import FULLSCREEN_CORNERS, FULLSCREEN_VERTEX, wrap_shadertoy
from dirax.optimize import animate
from dirax.optimize.images import psnr
from dirax.optimize.space import resampled

SIZE = (160, 160)
SECONDS_PER_KEY = 1.0


def draw(ctx, program, time: float) -> np.ndarray:
    """The shader at iTime = `time` over SIZE: (H, W, 3) in [0, 1], row 0 at the top."""
    w, h = SIZE
    if "iResolution" in program:
        program["iResolution"].value = (float(w), float(h), 1.0)
    program["iTime"].value = time
    corners = ctx.buffer(np.asarray(FULLSCREEN_CORNERS, dtype="f4").tobytes())
    vao = ctx.vertex_array(program, [(corners, "2f", "dx_corner")])
    texture = ctx.texture((w, h), 4, dtype="f4")
    fbo = ctx.framebuffer(color_attachments=[texture])
    fbo.use()
    vao.render(moderngl.TRIANGLES)
    pixels = np.frombuffer(fbo.read(components=4, dtype="f4"), dtype="f4").reshape(h, w, 4)
    for thing in (fbo, texture, vao, corners):
        thing.release()
    return pixels[::-1, :, :3].copy()


def main(folder: str, image_path: str) -> None:
    code = animate.export_sequence_glsl(folder, seconds_per_key=SECONDS_PER_KEY)
    ctx = moderngl.create_standalone_context(backend="egl")
    shader = ctx.program(vertex_shader=FULLSCREEN_VERTEX, fragment_shader=wrap_shadertoy(code))
    frames = animate.interpolate(folder, frames_per_key=2)  # keyframes and half-way frames
    row = []
    for i, frame in enumerate(frames):
        time = i * SECONDS_PER_KEY / 2
        got = draw(ctx, shader, time)
        view = resampled(frame.program(), SIZE)
        want = np.clip(np.asarray(view.render(*SIZE, frame.params, backend="jax")), 0, 1)
        kind = "keyframe" if i % 2 == 0 else "in-between"
        print(f"iTime {time:4.1f} s ({kind:10}): GL vs JAX {psnr(got, want):5.1f} dB")
        row.append(got)
    strip = np.concatenate(row, axis=1)
    Path(image_path).parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.round(strip * 255).astype(np.uint8)).save(image_path)
    print(f"wrote {image_path}")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
