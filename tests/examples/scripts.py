"""Test helper: import a script under examples/ (not a package) as a module, once."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

TARGETS = Path(__file__).resolve().parents[2] / "examples" / "targets"


def load_script(path: Path, name: str | None = None):
    """The module of the script at `path`, executed once and cached in sys.modules."""
    name = name or f"dirax_target_{path.stem}"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]
