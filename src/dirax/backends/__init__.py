"""Backends lower the IR they are given; they never import a transform.

`numpy` is the reference (the definition of semantics, importable without JAX); `jax` is the
default compiled backend, imported only when first asked for.
"""

from __future__ import annotations

import importlib

from dirax.errors import DiraxError

BACKENDS = {"numpy": "dirax.backends.numpy_ref", "jax": "dirax.backends.jax"}


def get_backend(name: str):
    """The backend module called `name`. Every backend provides the same
    `evaluate(graph, shape, params, inputs=None, *, seed, check, dtype=None) -> Evaluation`."""
    if name not in BACKENDS:
        raise DiraxError(f"unknown backend {name!r}; choose one of: {', '.join(BACKENDS)}")
    return importlib.import_module(BACKENDS[name])
