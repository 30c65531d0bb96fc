"""The shape of `dirax.cli`: no import circle, and `dirax.view` never imports the CLI.

Read from the source with `ast` (nothing is imported), so the test is fast and names the
offending file and line. Command modules may import `dirax.cli.args`, `dirax.cli.output` and
the API below; only `dirax.cli.main` (and `__main__`) imports the command modules.
"""

from __future__ import annotations

import ast
from pathlib import Path

import dirax

SRC = Path(dirax.__file__).parent
CLI = SRC / "cli"
SHARED = {"dirax.cli.args", "dirax.cli.output"}  # what every command module may use
RUNNERS = {"main", "__main__", "__init__"}


def imported_modules(path: Path) -> list[tuple[int, str]]:
    """(line, dotted module) of every import in the file, `from a import b` giving a.b too
    (b may be a submodule), relative imports resolved against the dirax package."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = ".".join(("dirax", *path.relative_to(SRC).parent.parts))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parent = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                base = f"{parent}.{base}" if base else parent
            found.append((node.lineno, base))
            found += [(node.lineno, f"{base}.{alias.name}") for alias in node.names]
    return found


def command_modules() -> list[Path]:
    shared = {name.rsplit(".", 1)[1] for name in SHARED}
    return sorted(p for p in CLI.glob("*.py") if p.stem not in RUNNERS | shared)


def test_the_cli_is_a_package_with_the_shared_modules():
    names = {p.stem for p in CLI.glob("*.py")}
    assert {"__init__", "__main__", "main", "args", "output"} <= names
    assert not list(SRC.glob("cli*.py")), "the old cli_*.py modules are back at the root"


def test_command_modules_import_neither_main_nor_each_other():
    commands = {f"dirax.cli.{p.stem}" for p in command_modules()}
    assert {"dirax.cli.info", "dirax.cli.render", "dirax.cli.export"} <= commands
    for path in command_modules():
        own = f"dirax.cli.{path.stem}"
        for line, module in imported_modules(path):
            if module == "dirax.cli" or not module.startswith("dirax.cli."):
                continue
            where = f"{path.relative_to(SRC)}:{line} imports {module}"
            assert module != "dirax.cli.main", where
            assert module not in commands or module == own, where


def test_shared_modules_import_no_command_module():
    for name in SHARED:
        path = CLI / f"{name.rsplit('.', 1)[1]}.py"
        for line, module in imported_modules(path):
            assert module in SHARED or not module.startswith("dirax.cli"), (
                f"{path.relative_to(SRC)}:{line} imports {module}"
            )


def test_the_package_init_imports_nothing_of_the_cli():
    for line, module in imported_modules(CLI / "__init__.py"):
        assert not module.startswith("dirax.cli"), f"cli/__init__.py:{line} imports {module}"


def test_nothing_below_the_cli_imports_it():
    for path in sorted([*(SRC / "view").rglob("*.py"), SRC / "loader.py"]):
        for line, module in imported_modules(path):
            assert not module.startswith("dirax.cli"), (
                f"{path.relative_to(SRC)}:{line} imports {module}: the view and the loader "
                "sit below the command line"
            )
