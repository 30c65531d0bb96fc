"""The package façade (src/dirax/__init__.py): lazy public names, and a core that loads without JAX.

Each import check runs in a fresh interpreter, since this test process has long loaded JAX.
"""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

import dirax

INIT = Path(dirax.__file__)
# heavy libraries the core must not pull in: JAX and optax above all (DESIGN: "the core IR and
# the NumPy reference must import without JAX"), and the plotting / SciPy stack with them
HEAVY = ("jax", "optax", "matplotlib", "scipy")
CORE_MODULES = (
    "dirax",
    "dirax.errors",
    "dirax.ir",
    "dirax.analysis",
    "dirax.transforms",
    "dirax.transforms.adelta",
    "dirax.transforms.smooth",
    "dirax.transforms.offset",
    "dirax.dsl",
    "dirax.dsl.functions",
    "dirax.dsl.program",
    "dirax.dsl.raymarch",
    "dirax.backends.numpy_ref",
)


def run_python(code: str) -> str:
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr
    return result.stdout


@pytest.mark.parametrize("module", CORE_MODULES)
def test_core_module_loads_no_heavy_library(module):
    code = f"import sys, {module}; print(*[m for m in {HEAVY!r} if m in sys.modules])"
    loaded = run_python(code).split()
    assert loaded == [], f"`import {module}` loads {loaded}"


def test_every_public_name_resolves_and_is_listed():
    names = set(dirax.__all__)
    assert len(names) == len(dirax.__all__), "a name is listed twice in __all__"
    assert names <= set(dir(dirax))
    for name in dirax.__all__:
        assert getattr(dirax, name) is not None, name


def test_unknown_name_raises_attribute_error():
    with pytest.raises(AttributeError, match="no_such_name"):
        dirax.no_such_name  # noqa: B018
    assert not hasattr(dirax, "no_such_name")


def static_imports() -> dict[str, str]:
    """name -> module, from the `if TYPE_CHECKING:` block type checkers read."""
    tree = ast.parse(INIT.read_text())
    block = next(
        node
        for node in tree.body
        if isinstance(node, ast.If) and getattr(node.test, "id", None) == "TYPE_CHECKING"
    )
    return {
        alias.asname or alias.name: node.module
        for node in block.body
        if isinstance(node, ast.ImportFrom)
        for alias in node.names
    }


def test_static_imports_match_the_lazy_names():
    """The TYPE_CHECKING imports and the lazy table name the same objects."""
    static = static_imports()
    defined_here = {"jax_function"}  # a wrapper in __init__, so that JAX loads only on a call
    assert set(static) == set(dirax.__all__) - defined_here
    for name, module in static.items():
        assert getattr(dirax, name) is getattr(importlib.import_module(module), name), name


def test_program_stays_the_decorator_after_its_submodule_loads():
    """`dirax.program` is a submodule and the decorator; importing the first keeps the second."""
    code = (
        "import sys, dirax.program, dirax as dx\n"
        "module = sys.modules['dirax.program']\n"
        "assert dx.program is module.program, dx.program\n"
        "from dirax.program import program\n"
        "assert program is dx.program\n"
        "print('ok')"
    )
    assert run_python(code).strip() == "ok"


def test_user_code_spelling_still_works():
    """Built-in shaders (`import dirax as dx`, `@dx.program`) load and render through the façade."""
    code = (
        "import sys, dirax as dx\n"
        "from dirax.shaders import BUILTINS\n"
        "program = BUILTINS['circle']\n"
        "assert isinstance(program, dx.Program), type(program)\n"
        "image = program.render(8, 6, backend='numpy')\n"
        "assert image.shape[:2] == (6, 8), image.shape\n"
        "print('jax' in sys.modules)"
    )
    assert run_python(code).strip() == "False", "rendering on NumPy loaded JAX"
