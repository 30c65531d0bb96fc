"""Bad program specs and bad program files: each is a ProgramLoadError that says what to do."""

from __future__ import annotations

import textwrap

import pytest

import dirax as dx
from dirax.errors import ProgramLoadError
from dirax.loader import load_program
from dirax.shaders import BUILTINS

GOOD = """
import dirax as dx

@dx.program(params={"r": dx.param(10.0, lo=1, hi=50)})
def blob(x, y, p):
    return dx.select(dx.length(dx.vec2(x, y)) < p.r, 1.0, 0.0)
"""

TWO = (
    GOOD
    + """

@dx.program(params={"a": dx.param(0.5)})
def flat(x, y, p):
    return p.a
"""
)


def write(tmp_path, name: str, text: str):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def load_error(spec) -> str:
    with pytest.raises(ProgramLoadError) as info:
        load_program(str(spec))
    return str(info.value)


def test_builtin_names_load():
    for name, program in BUILTINS.items():
        assert load_program(name) is program


def test_unknown_name_lists_builtins():
    message = load_error("olympic")
    assert "no built-in program 'olympic'" in message
    for name in BUILTINS:
        assert name in message
    assert ".py" in message  # says how to load a file instead


def test_missing_file(tmp_path):
    message = load_error(tmp_path / "nope.py")
    assert "nope.py" in message and "does not exist" in message


def test_folder_is_not_a_file(tmp_path):
    (tmp_path / "dir.py").mkdir()
    assert "is a folder" in load_error(tmp_path / "dir.py")


def test_single_program_file_loads(tmp_path):
    program = load_program(str(write(tmp_path, "blob.py", GOOD)))
    assert isinstance(program, dx.Program) and program.name == "blob"
    assert program.render(8, 8, backend="numpy").shape == (8, 8)


def test_syntax_error_reports_file_and_line(tmp_path):
    path = write(tmp_path, "broken.py", "import dirax as dx\n\ndef f(x:\n    return x\n")
    message = load_error(path)
    assert f"{path}:3: syntax error" in message
    assert "def f(x:" in message  # the offending line
    assert "Traceback" not in message


def test_import_error_reports_exception_and_line(tmp_path):
    path = write(tmp_path, "crash.py", "import dirax as dx\n\nvalue = 1 / 0\n")
    message = load_error(path)
    assert f"{path}:3" in message
    assert "ZeroDivisionError: division by zero" in message
    assert "value = 1 / 0" in message


def test_missing_module_on_import(tmp_path):
    path = write(tmp_path, "deps.py", "import dirax as dx\nimport no_such_module_xyz\n")
    message = load_error(path)
    assert f"{path}:2" in message and "ModuleNotFoundError" in message
    assert "no_such_module_xyz" in message


def test_dirax_error_on_import_is_wrapped(tmp_path):
    bad = "import dirax as dx\nP = dx.param(1.0, lo=5, hi=2)\n"
    message = load_error(write(tmp_path, "decl.py", bad))
    assert "ParamError" in message and "exceeds" in message and "decl.py:2" in message


def test_file_without_programs_is_not_a_program_file(tmp_path):
    message = load_error(write(tmp_path, "plain.py", "x = 1\n"))
    assert "not a program file" in message and "@dx.program" in message


def test_several_programs_need_a_name(tmp_path):
    path = write(tmp_path, "two.py", TWO)
    message = load_error(path)
    assert "2 programs" in message and "blob" in message and "flat" in message
    assert f"{path}:blob" in message  # shows how to pick one
    assert load_program(f"{path}:flat").name == "flat"


def test_unknown_name_in_file(tmp_path):
    path = write(tmp_path, "two.py", TWO)
    message = load_error(f"{path}:glow")
    assert "no program called 'glow'" in message and "blob, flat" in message


def test_programs_imported_from_elsewhere_are_not_counted(tmp_path):
    text = GOOD + "\nfrom dirax.shaders import circle\n"
    assert load_program(str(write(tmp_path, "mixed.py", text))).name == "blob"


def test_file_may_import_its_neighbours(tmp_path):
    write(tmp_path, "helpers.py", "RADIUS = 12.0\n")
    text = GOOD.replace("import dirax as dx", "import dirax as dx\nfrom helpers import RADIUS")
    text = text.replace("dx.param(10.0", "dx.param(RADIUS")
    program = load_program(str(write(tmp_path, "uses.py", text)))
    assert program.defaults["r"] == 12.0
