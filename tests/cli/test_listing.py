"""`dirax list`: every built-in with its parameter counts and its docstring's first sentence."""

from __future__ import annotations

from dirax.cli.output import first_line
from dirax.shaders import BUILTINS
from tests.cli.running import run


def test_list_shows_every_builtin_with_description_and_counts(capsys):
    out, _ = run(capsys, "list")
    lines = out.strip().splitlines()
    assert len(lines) == len(BUILTINS)
    for name, line in zip(BUILTINS, lines, strict=True):
        assert line.startswith(name)
    rings = next(line for line in lines if line.startswith("olympic_rings"))
    assert "50 params (80 values)" in rings and "Ten interlocking rings" in rings
    circle = next(line for line in lines if line.startswith("circle"))
    assert "4 params (6 values)" in circle and "filled disk" in circle


def test_list_shows_each_programs_first_sentence():
    doc = """A disk lit by one
    directional light (see ch. 5 of the text). More detail.

    Second paragraph."""
    assert first_line(doc) == "A disk lit by one directional light (see ch. 5 of the text)."
    assert first_line(None) == "(no description)"
    long = first_line("word " * 40)
    assert long.endswith(" ...") and len(long) <= 114
