"""Imports point down the layers only (docs/layout.md, DESIGN.md "Dependency rules").

Every module under src/dirax is parsed with `ast` and mapped to a layer by its path, so the map
holds for flat files and for packages alike (`cli.py` or `cli/`, `compile.py` or `compile/`,
`backends/jax_backend.py` or `backends/jax/`). Every import counts, the lazy ones inside
functions too (a lazy import is still a dependency), and so does a string naming a dirax module
(the tables `importlib.import_module` reads); only `if TYPE_CHECKING:` blocks are left out.

Layers, bottom to top (rank; two layers of one rank may not import each other):

    0 errors       the leaf: exception classes, warn_user
    1 ir           imports nothing else of dirax
    2 analysis     reads ir
    3 transforms   IR -> IR; never a backend
    4 dsl          traces Python to IR. It sits above transforms, not below: `dsl/raymarch.py`
                   differentiates the loop's SDF while tracing (`transforms.ad.node_vjp`), and
                   no transform, analysis or backend reads the DSL. It shares rank 4 with
    4 backends     which lower the IR they are given: neither imports the other
    5 api          compile (the one path through transforms and backends) and the user-facing
                   objects: program, gradients, jax_api, random_variables, raymarching,
                   smoothing, export
    6 apps         optimize, tune, view, scenes, shaders, audio, learn, scale, glsl (GLSL
                   import), loader (it resolves SHADER names against the built-in shaders
                   and .glsl files), and the package
                   façade `dirax/__init__.py` (it exports fit, tune_smoothing, scene)
    7 cli          cli.py / cli/ and the cli_*.py modules: the only ones that parse arguments

and two rules ranks cannot say: backends never import a transform, and no module but compile
imports both a transform and a backend (the façade only names them).
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import dirax

PACKAGE_DIR = Path(dirax.__file__).parent

LAYER_RANKS = {
    "errors": 0,
    "ir": 1,
    "analysis": 2,
    "transforms": 3,
    "dsl": 4,
    "backends": 4,
    "api": 5,
    "apps": 6,
    "cli": 7,
}
# the first name below dirax/ (file stem or folder) -> layer; `cli_*` files are matched apart
TOP_LEVEL_LAYERS = {
    "errors": "errors",
    "ir": "ir",
    "analysis": "analysis",
    "transforms": "transforms",
    "dsl": "dsl",
    "backends": "backends",
    **dict.fromkeys(
        (
            "compile",
            "program",
            "gradients",
            "jax_api",
            "random_variables",
            "raymarching",
            "smoothing",
            "export",
        ),
        "api",
    ),
    **dict.fromkeys(
        # loader resolves a SHADER argument against the built-in shaders and user files: it sits
        # with the applications that take one (cli, view, tune), not in the API below them
        (
            "optimize",
            "tune",
            "view",
            "scenes",
            "shaders",
            "audio",
            "learn",
            "scale",
            "loader",
            "glsl",  # GLSL import: writes Python that calls the DSL; loader uses it for .glsl
            "__init__",
        ),
        "apps",
    ),
    "cli": "cli",
}

# Known violations on today's tree, each (importer, imported) with the reason; issue 13 removes
# them. An entry that no longer occurs fails the test too: delete it when its import goes.
ALLOWED = {
    ("dirax.smoothing", "transforms+backends"): "smoothing compiles through dirax.compile and "
    "reads only option types from transforms.smooth; its constant-rho probe still samples a "
    "small grid with numpy_ref.evaluate_region directly (the numpy evaluate would add "
    "non-finite warnings the probe must not give)",
}


@dataclass(frozen=True)
class Import:
    importer: str
    imported: str
    line: int


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE_DIR.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def all_modules() -> dict[str, Path]:
    return {module_name(path): path for path in sorted(PACKAGE_DIR.rglob("*.py"))}


def layer_of(module: str) -> str:
    parts = module.split(".")
    top = parts[1] if len(parts) > 1 else "__init__"
    if top.startswith("cli_"):
        return "cli"
    assert top in TOP_LEVEL_LAYERS, f"{module}: place `{top}` in a layer in TOP_LEVEL_LAYERS"
    return TOP_LEVEL_LAYERS[top]


def is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


class ImportCollector(ast.NodeVisitor):
    """The dirax modules one module imports, wherever the import statement stands."""

    def __init__(self, module: str, is_package: bool, known: set[str]):
        self.module, self.known, self.found = module, known, []
        self.package = module if is_package else module.rpartition(".")[0]

    def add(self, target: str, node: ast.AST) -> None:
        if target == "dirax" or target.startswith("dirax."):
            self.found.append(Import(self.module, target, node.lineno))

    def visit_If(self, node: ast.If) -> None:
        if is_type_checking(node.test):  # for type checkers only: never run
            for child in node.orelse:
                self.visit(child)
        else:
            self.generic_visit(node)

    def visit_Import(self, node: ast.Import) -> None:
        for alias in node.names:
            self.add(alias.name, node)

    def visit_ImportFrom(self, node: ast.ImportFrom) -> None:
        base = node.module or ""
        if node.level:  # relative: climb from this module's package
            anchor = self.package.split(".")[: len(self.package.split(".")) - node.level + 1]
            base = ".".join([*anchor, base] if base else anchor)
        for alias in node.names:  # `from dirax import gradients` imports a module
            submodule = f"{base}.{alias.name}"
            self.add(submodule if submodule in self.known else base, node)

    def visit_Constant(self, node: ast.Constant) -> None:
        if isinstance(node.value, str) and node.value in self.known:
            self.add(node.value, node)  # a module named for importlib.import_module


def collect_imports() -> list[Import]:
    modules = all_modules()
    imports = []
    for module, path in modules.items():
        collector = ImportCollector(module, path.name == "__init__.py", set(modules))
        collector.visit(ast.parse(path.read_text(), filename=str(path)))
        imports.extend(item for item in collector.found if item.imported != module)
    return list(dict.fromkeys(imports))  # one entry per imported module and line


def climbs(item: Import) -> bool:
    """An import that points up, or sideways into a sibling layer of the same rank."""
    source, target = layer_of(item.importer), layer_of(item.imported)
    if source == target:
        return False
    if (source, target) == ("backends", "transforms"):
        return True
    return LAYER_RANKS[target] >= LAYER_RANKS[source]


def violations() -> dict[tuple[str, str], list[Import]]:
    """(importer, imported) -> where; `transforms+backends` for a second compile path."""
    found: dict[tuple[str, str], list[Import]] = {}
    imports = collect_imports()
    for item in imports:
        if climbs(item):
            found.setdefault((item.importer, item.imported), []).append(item)
    for importer in {item.importer for item in imports}:
        if importer == "dirax" or importer.split(".")[1] == "compile":
            continue  # the façade only names modules; compile is the one path through both
        mine = [item for item in imports if item.importer == importer]
        layers = {layer_of(item.imported) for item in mine}
        if {"transforms", "backends"} <= layers:
            both = [item for item in mine if layer_of(item.imported) in {"transforms", "backends"}]
            found[(importer, "transforms+backends")] = both
    return found


def describe(key: tuple[str, str], where: list[Import]) -> str:
    lines = ", ".join(f"{item.imported} (line {item.line})" for item in where)
    importer, imported = key
    return f"{importer} [{layer_of(importer)}] -> {imported}: {lines}"


def test_every_module_has_a_layer():
    for module in all_modules():
        assert layer_of(module) in LAYER_RANKS


def test_imports_point_down():
    found = violations()
    new = [describe(key, where) for key, where in sorted(found.items()) if key not in ALLOWED]
    assert not new, "imports that climb the layers (docs/layout.md):\n" + "\n".join(new)


def test_allow_list_has_no_stale_entries():
    stale = sorted(set(ALLOWED) - set(violations()))
    assert not stale, f"these imports are gone: delete them from ALLOWED: {stale}"


def test_collector_sees_lazy_and_relative_imports_and_skips_type_checking():
    source = (
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n"
        "    from dirax.cli import main\n"
        "from . import node\n"
        "def f():\n"
        "    from dirax import backends\n"
        "    return 'dirax.transforms.ad'\n"
    )
    known = {"dirax.ir.node", "dirax.backends", "dirax.transforms.ad", "dirax.cli"}
    collector = ImportCollector("dirax.ir.graph", False, known)
    collector.visit(ast.parse(source))
    imported = sorted(item.imported for item in collector.found)
    assert imported == ["dirax.backends", "dirax.ir.node", "dirax.transforms.ad"]
