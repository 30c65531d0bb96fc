"""`dirax import` writes a program file that loads as the .glsl does; .glsl is a SHADER."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from dirax.cli.main import main
from dirax.glsl import load_glsl
from dirax.loader import load_program

HEART = Path(__file__).resolve().parents[2] / "examples" / "glsl" / "heart.glsl"


def test_import_writes_a_readable_program_that_loads(tmp_path, capsys):
    target = tmp_path / "heart.py"
    assert main(["import", str(HEART), "-o", str(target), "--params", "SCALE"]) == 0
    assert "wrote" in capsys.readouterr().out
    code = target.read_text(encoding="utf-8")
    assert "h = ((a * a) * a) - ((((p_.x * p_.x) * p_.y) * p_.y) * p_.y)  # 12: float h" in code
    from_file, direct = load_program(str(target)), load_glsl(HEART)
    assert [p.name for p in from_file.params] == [p.name for p in direct.params]
    np.testing.assert_array_equal(
        from_file.render(16, 16, backend="numpy"), direct.render(16, 16, backend="numpy")
    )


def test_import_to_stdout_and_glsl_as_shader(tmp_path, capsys):
    assert main(["import", str(HEART), "-o", "-"]) == 0
    assert capsys.readouterr().out.startswith('"""heart: a dirax program imported from')
    png = tmp_path / "heart.png"
    assert (
        main(["render", str(HEART), "-o", str(png), "--size", "16x16", "--backend", "numpy"]) == 0
    )
    assert Image.open(png).size == (16, 16)
