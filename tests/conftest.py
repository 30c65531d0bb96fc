"""Shared test fixtures: small grids and a helper to build graphs from expressions."""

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
