"""`dirax info`: a program's facts, its IR with --dump, the IR after one pass with --dump-after."""

from __future__ import annotations

import pytest

from dirax.cli.main import main
from dirax.compile import PASSES, TRANSFORMS, compile_graph
from dirax.ir.printer import dump
from dirax.shaders import BUILTINS
from tests.cli.running import run


def test_info_mentions_dirac_params(capsys):
    out, _ = run(capsys, "info", "circle")
    assert "program   circle" in out
    assert "axes      x, y" in out
    assert "Dirac params (move a discontinuity): cx, cy, r" in out
    assert "output continuity: discontinuous" in out
    color = next(line for line in out.splitlines() if line.strip().startswith("color"))
    assert "vec3" in color and "range [0, 1]" in color and "Dirac" not in color
    assert "nodes     " in out and "select" in out


def test_info_dump_prints_ir(capsys):
    out, _ = run(capsys, "info", "ring", "--dump")
    assert "graph ring(axes: x, y" in out and "out channel2 =" in out and "ring.py:" in out


def test_info_of_a_file(capsys, tmp_path):
    path = tmp_path / "grey.py"
    path.write_text(
        "import dirax as dx\n\n@dx.program(params={'g': dx.param(0.5, lo=0, hi=1)})\n"
        "def grey(x, y, p):\n    '''Flat grey.'''\n    return p.g\n"
    )
    out, _ = run(capsys, "info", str(path))
    assert "program   grey" in out and "Flat grey." in out
    assert "Dirac params (move a discontinuity): none" in out
    assert "output continuity: continuous" in out


def test_info_dump_after_trace_prints_the_traced_ir(capsys):
    out, _ = run(capsys, "info", "circle", "--dump-after", "trace")
    assert "program   circle" in out  # the facts come first, as with --dump
    header, _, ir = out.partition("--- IR after trace ---\n")
    assert "output continuity: discontinuous" in header
    assert ir.rstrip("\n") == dump(compile_graph(BUILTINS["circle"])).rstrip("\n")


@pytest.mark.parametrize("name", ["ad", "adelta", "smooth"])
def test_info_dump_after_a_transform_prints_its_graph(capsys, name):
    assert name in TRANSFORMS
    out, _ = run(capsys, "info", "circle", "--dump-after", name)
    _, _, ir = out.partition(f"--- IR after {name} ---\n")
    assert ir.rstrip("\n") == dump(compile_graph(BUILTINS["circle"], name)).rstrip("\n")
    assert ir.rstrip("\n") != dump(compile_graph(BUILTINS["circle"])).rstrip("\n")


def test_info_dump_after_an_unknown_pass_names_the_passes(capsys):
    assert main(["info", "circle", "--dump-after", "adjoint"]) == 2
    out, err = capsys.readouterr()
    assert out == ""  # refused before anything is printed
    assert err.startswith("dirax: error: --dump-after: unknown pass 'adjoint'; the passes are: ")
    for name in PASSES:
        assert name in err
    assert "Traceback" not in err
