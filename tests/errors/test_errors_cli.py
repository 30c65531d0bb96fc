"""Bad command lines: every user error is `dirax: error: ...` on stderr, exit status 2, and no
traceback. Run in-process through `dirax.cli.main.main`, plus one run of the real entry point."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from dirax.cli.main import main

SMALL = ["--size", "16x12"]


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def assert_error(capsys, *argv) -> str:
    code, out, err = run(capsys, *argv)
    assert code == 2, (out, err)
    assert err.startswith("dirax: error: "), err
    assert "Traceback" not in err
    return err


def params_file(tmp_path, content) -> str:
    path = tmp_path / "p.json"
    path.write_text(content if isinstance(content, str) else json.dumps(content))
    return str(path)


def test_output_in_missing_folder(capsys, tmp_path):
    target = tmp_path / "no" / "such" / "out.png"
    err = assert_error(capsys, "render", "circle", *SMALL, "-o", str(target))
    assert "does not exist" in err and "create it" in err and str(target.parent) in err
    assert not target.parent.exists()  # not created behind the user's back


def test_output_not_png(capsys, tmp_path):
    err = assert_error(capsys, "render", "circle", *SMALL, "-o", str(tmp_path / "a.jpg"))
    assert ".png" in err


@pytest.mark.parametrize("size", ["64", "64x", "x64", "64*64", "axb", "0x10", "-3x4"])
def test_bad_size(capsys, tmp_path, size):
    err = assert_error(capsys, "render", "circle", f"--size={size}", "-o", str(tmp_path / "a.png"))
    assert "--size" in err
    assert "expected WxH such as 256x256" in err or "at least 1" in err


def test_params_file_missing(capsys, tmp_path):
    err = assert_error(capsys, "render", "circle", *SMALL, "--params", str(tmp_path / "x.json"))
    assert "x.json" in err and "does not exist" in err


def test_params_bad_json(capsys, tmp_path):
    path = params_file(tmp_path, '{"r": 3,\n "cx": }')
    err = assert_error(capsys, "render", "circle", *SMALL, "--params", path)
    assert f"{path}:2:" in err and "not valid JSON" in err


@pytest.mark.parametrize("content", [[1, 2], 3, "null", '"circle"'])
def test_params_not_an_object(capsys, tmp_path, content):
    path = params_file(tmp_path, content if isinstance(content, str) else json.dumps(content))
    err = assert_error(capsys, "render", "circle", *SMALL, "--params", path)
    assert "expected a JSON object" in err


def test_params_unknown_name(capsys, tmp_path):
    path = params_file(tmp_path, {"radus": 3})
    err = assert_error(capsys, "render", "circle", *SMALL, "--params", path)
    assert path in err and "no parameter 'radus'" in err


def test_params_wrong_size(capsys, tmp_path):
    path = params_file(tmp_path, {"color": [1, 0]})
    err = assert_error(capsys, "render", "circle", *SMALL, "--params", path)
    assert "'color'" in err and "a vector of 3" in err


@pytest.mark.parametrize("value", ["big", None, True, {"a": 1}, [[1, 2, 3]]])
def test_params_not_numbers(capsys, tmp_path, value):
    path = params_file(tmp_path, {"r": value})
    err = assert_error(capsys, "render", "circle", *SMALL, "--params", path)
    assert "'r'" in err and ("must be numbers" in err or "flat sequence" in err)


def test_range_warning_is_printed_and_render_goes_on(capsys, tmp_path):
    out_png = tmp_path / "a.png"
    path = params_file(tmp_path, {"r": 500})
    code, out, err = run(capsys, "render", "circle", *SMALL, "--params", path, "-o", str(out_png))
    assert code == 0 and out_png.exists()
    assert err.startswith("dirax: warning: ") and "outside its declared range" in err


NAN_SHADER = """
import dirax as dx

@dx.program(params={"a": dx.param(-1.0)})
def bad(x, y, p):
    return dx.sqrt(p.a * x)
"""


def test_nan_warning_and_check(capsys, tmp_path):
    shader = tmp_path / "nan.py"
    shader.write_text(NAN_SHADER)
    out_png = str(tmp_path / "nan.png")
    code, out, err = run(capsys, "render", str(shader), *SMALL, "-o", out_png)
    assert code == 0
    assert "dirax: warning: " in err and "NaN/Inf" in err and "--check" in err
    err = assert_error(capsys, "render", str(shader), *SMALL, "-o", out_png, "--check")
    assert "first node to do so is sqrt" in err and f"{shader}:6" in err


def test_trace_error_from_a_file(capsys, tmp_path):
    shader = tmp_path / "iffy.py"
    shader.write_text(NAN_SHADER.replace("return dx.sqrt(p.a * x)", "return 1.0 if x > 2 else 0.0"))
    err = assert_error(capsys, "info", str(shader))
    assert f"{shader}:6" in err and "dx.select" in err


def test_load_errors_go_through_main(capsys, tmp_path):
    assert "no built-in program 'nope'" in assert_error(capsys, "info", "nope")
    broken = tmp_path / "broken.py"
    broken.write_text("def (:\n")
    assert f"{broken}:1: syntax error" in assert_error(capsys, "render", str(broken))


def test_usage_errors_exit_2(capsys):
    code, _, err = run(capsys, "render")
    assert code == 2 and "SHADER" in err
    code, _, err = run(capsys, "render", "circle", "--backend", "cuda")
    assert code == 2 and "invalid choice" in err
    code, _, err = run(capsys, "frobnicate")
    assert code == 2


@pytest.mark.parametrize("argv", [[], ["list"], ["info"], ["render"]])
def test_help_everywhere(capsys, argv):
    code, out, _ = run(capsys, *argv, "--help")
    assert code == 0 and out.startswith("usage: dirax")


def test_entry_point_runs_as_a_module():
    done = subprocess.run(
        [sys.executable, "-m", "dirax.cli", "--help"], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0, done.stderr
    assert "render" in done.stdout and "info" in done.stdout and "list" in done.stdout
    done = subprocess.run(
        [sys.executable, "-m", "dirax.cli", "info", "nope"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2 and done.stderr.startswith("dirax: error: ")


def test_bad_seed(capsys, tmp_path):
    err = assert_error(capsys, "render", "circle", *SMALL, "--seed", "-1")
    assert "--seed" in err and "[0, 2**32)" in err
