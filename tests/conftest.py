"""Shared test fixtures: a seeded generator and a headless GL context."""

from __future__ import annotations

import os

import numpy as np
import pytest

# JAX on 2 CPU cores: keep it quiet and deterministic.
os.environ.setdefault("JAX_PLATFORMS", "cpu")
os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false")


@pytest.fixture
def rng():
    return np.random.default_rng(0)


@pytest.fixture(scope="module")
def gl():
    """A headless OpenGL context (moderngl on EGL, e.g. Mesa llvmpipe), or a skip saying what
    to install."""
    try:
        import moderngl
    except ImportError:
        pytest.skip("moderngl not installed: pip install 'moderngl>=5.8,<6'")
    try:
        ctx = moderngl.create_standalone_context(backend="egl")
    except Exception as error:  # no libEGL, no driver, no device: say so and skip
        pytest.skip(
            f"no headless OpenGL context through EGL ({error}): "
            "apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri"
        )
    yield ctx
    ctx.release()
