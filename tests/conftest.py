"""Shared test fixtures: a seeded generator and a headless GL context."""

from __future__ import annotations

import os
import shutil
import tempfile

import numpy as np
import pytest

# JAX on 2 CPU cores: keep it quiet and deterministic.
os.environ.setdefault("JAX_PLATFORMS", "cpu")
os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false")

# JAX's persistent compilation cache in a folder of this run: many tests build the same
# programs in their own fixtures, and identical HLO is then compiled by XLA once (about a
# third less CPU time on the fit tests, measured with an empty folder). Set on this process
# only, not through the environment: the CLI tests that stop a subprocess while it compiles
# must see it compile.
import jax  # noqa: E402  (after the environment above, which JAX reads on import)

_JAX_CACHE = tempfile.mkdtemp(prefix="dirax-tests-jax-cache-")
jax.config.update("jax_compilation_cache_dir", _JAX_CACHE)
jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)


def pytest_unconfigure(config):
    shutil.rmtree(_JAX_CACHE, ignore_errors=True)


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
