"""Every backend has the same `evaluate` contract, and the backend modules import one way.

The contract: `evaluate(graph, shape, params, inputs=None, *, seed, check, dtype=None)`, so
callers never special-case a backend; the JAX backend refuses a dtype it cannot run itself.
The import direction inside `backends/jax/`: lowering <- dense <- sparse <- the package, and
no module imports another's private names."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import numpy as np
import pytest

import dirax as dx
from dirax.backends import BACKENDS, get_backend
from dirax.errors import DiraxError

BACKENDS_DIR = Path(__file__).resolve().parents[2] / "src" / "dirax" / "backends"


@dx.program(params={"a": dx.param(0.5)})
def tilt(x, y, p):
    return x * p.a + y


def test_every_backend_takes_the_same_arguments():
    shared = ["graph", "shape", "params", "inputs", "seed", "check", "dtype"]
    for name in BACKENDS:
        parameters = inspect.signature(get_backend(name).evaluate).parameters
        assert list(parameters)[: len(shared)] == shared, name
        for keyword in ("seed", "check", "dtype"):
            assert parameters[keyword].kind is inspect.Parameter.KEYWORD_ONLY, (name, keyword)
        assert parameters["dtype"].default is None


def test_the_jax_backend_refuses_float64_itself():
    jax_backend = get_backend("jax")
    with pytest.raises(DiraxError, match="the jax backend runs float32; use backend='numpy'"):
        jax_backend.evaluate(tilt.graph, (4, 3), {"a": np.array([0.5])}, dtype=np.float64)
    with pytest.raises(DiraxError, match="the jax backend runs float32"):
        tilt.render(4, 3, backend="jax", dtype="float64")
    same = jax_backend.evaluate(tilt.graph, (4, 3), {"a": np.array([0.5])}, dtype="float32")
    np.testing.assert_array_equal(same.fields[0], tilt.render(4, 3, backend="jax"))
    assert tilt.render(4, 3, backend="numpy", dtype="float64").dtype == np.float64


def _imports(path: Path) -> list[ast.ImportFrom]:
    return [n for n in ast.walk(ast.parse(path.read_text())) if isinstance(n, ast.ImportFrom)]


def test_no_private_names_are_imported_across_backend_modules():
    for path in BACKENDS_DIR.rglob("*.py"):
        for node in _imports(path):
            private = [a.name for a in node.names if a.name.startswith("_")]
            assert not private, f"{path.name} imports {private} from {node.module}"


def test_the_jax_modules_import_one_way():
    order = ["lowering", "dense", "sparse"]  # each may import only those before it
    for i, name in enumerate(order):
        for node in _imports(BACKENDS_DIR / "jax" / f"{name}.py"):
            module = node.module or ""
            assert module != "dirax.backends.jax", f"{name}.py imports its own package"
            if module.startswith("dirax.backends.jax."):
                assert module.rsplit(".", 1)[1] in order[:i], f"{name}.py imports {module}"
