"""The smoothing example of docs/smoothing.md runs, and its smoothed render beats the aliased one
against 16 x 16 supersampling (the numbers quoted in the doc)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "examples" / "smoothing_strip.py"


def test_smoothing_strip(tmp_path):
    spec = importlib.util.spec_from_file_location("dirax_example_smoothing_strip", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    errors = module.render_strip(tmp_path / "strip.png")
    assert (tmp_path / "strip.png").stat().st_size > 0
    assert errors["smoothed"] < 0.6 * errors["aliased"]  # measured: 0.087 vs 0.163
