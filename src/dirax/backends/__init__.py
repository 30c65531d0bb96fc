"""Backends lower the IR they are given; they never import a transform.

`numpy` is the reference (the definition of semantics, importable without JAX); `jax` is the
default compiled backend, imported only when first asked for.
"""

from __future__ import annotations

import importlib

from dirax.errors import DiraxError

BACKENDS = {"numpy": "dirax.backends.numpy_ref", "jax": "dirax.backends.jax_backend"}


def get_backend(name: str):
    """The backend module called `name` (it provides `evaluate(graph, shape, params, ...)`)."""
    if name not in BACKENDS:
        raise DiraxError(f"unknown backend {name!r}; choose one of: {', '.join(BACKENDS)}")
    return importlib.import_module(BACKENDS[name])
