"""Rendering an original GLSL file with Mesa (moderngl on EGL), as Shadertoy would."""

from __future__ import annotations

import numpy as np

from dirax.backends.glsl_shader import wrap_shadertoy
from tests.backends.test_glsl import render_gl


def render_original(ctx, source: str, size) -> np.ndarray:
    """The shader's fragColor.rgb over a (width, height) canvas: (H, W, 3), row 0 at the top."""
    return render_gl(ctx, wrap_shadertoy(source), size)[..., :3]
