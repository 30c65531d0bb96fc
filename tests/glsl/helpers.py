"""Shared by the GLSL round-trip test and benchmarks/glsl_roundtrip.py."""

from __future__ import annotations

import numpy as np

from dirax.shaders import default_size


def small_size(program, across: int) -> tuple[int, int]:
    w, h = default_size(program)
    scale = across / max(w, h)
    return max(1, round(w * scale)), max(1, round(h * scale))


def as_rgb(image: np.ndarray, scalar: bool, vector_param: bool = False) -> np.ndarray:
    """A scalar program's output as the imported program's grey RGB."""
    image = np.asarray(image, np.float64)
    if not scalar:
        return image
    axis = -2 if vector_param else -1
    return np.repeat(np.expand_dims(image, axis), 3, axis=axis)


def relative(a: np.ndarray, b: np.ndarray) -> float:
    scale = max(float(np.nanmax(np.abs(a))), 1e-12)
    return float(np.nanmax(np.abs(a - b))) / scale
