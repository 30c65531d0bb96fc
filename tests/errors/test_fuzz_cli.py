"""Fuzzing the command line (issue 14): random combinations of commands, sizes, backends,
parameter files (malformed JSON, wrong types, missing files), shader files (syntax errors,
imports that raise) and numbers, run in-process through `dirax.cli.main.main` and twice
through a real subprocess. No run may end in a Python traceback or a signal: only exit 0
(done), 2 (a clear `dirax: error:` or a usage error) or 130 (interrupted).

Bounded for CI: derandomized (the same examples every run), tiny sizes, no `fit`.
"""

from __future__ import annotations

import contextlib
import io
import subprocess
import sys
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dirax.cli.main import main

WORK = Path(tempfile.mkdtemp(prefix="dirax-fuzz-"))
SRC = str(Path(__file__).resolve().parents[2] / "src")
ALLOWED_EXITS = {0, 2, 130}

PARAM_FILES = {
    "good": '{"r": 3, "color": [0, 1, 0]}',
    "empty": "",
    "truncated": '{"r": 3,',
    "list": "[1, 2]",
    "nested": '{"r": [[1]]}',
    "string": '{"r": "big"}',
    "nan": '{"r": NaN}',
    "unknown": '{"radius": 3}',
    "bool": '{"cx": true}',
    "huge": '{"r": 1e308}',
    "binary": "\udcff\udcfe",
}
SHADER_FILES = {
    "ok.py": "import dirax as dx\n\n@dx.program(params={'a': dx.param(0.5, lo=0, hi=1)})\n"
    "def ok(x, y, p):\n    return dx.select(x < p.a * 8, 1.0, 0.0)\n",
    "syntax.py": "def broken(:\n",
    "raises.py": "raise RuntimeError('boom')\n",
    "empty.py": "",
    "nan_default.py": "import dirax as dx\n\n@dx.program(params={'a': dx.param(float('nan'))})\n"
    "def f(x, y, p):\n    return x\n",
    "pyif.py": "import dirax as dx\n\n@dx.program(params={'a': dx.param(0.5)})\n"
    "def f(x, y, p):\n    return 1.0 if x > p.a else 0.0\n",
}


def _write_inputs() -> None:
    for name, text in PARAM_FILES.items():
        (WORK / f"{name}.json").write_text(text, encoding="utf-8", errors="surrogateescape")
    for name, text in SHADER_FILES.items():
        (WORK / name).write_text(text, encoding="utf-8")
    (WORK / "image.png").write_bytes(b"\x89PNG\r\n\x1a\nnot really")


_write_inputs()

shaders = st.sampled_from(
    [
        "circle",
        "rectangle",
        "ring",
        "nosuchshader",
        str(WORK / "ok.py"),
        str(WORK / "ok.py:ok"),
        str(WORK / "ok.py:missing"),
        str(WORK / "syntax.py"),
        str(WORK / "raises.py"),
        str(WORK / "empty.py"),
        str(WORK / "nan_default.py"),
        str(WORK / "pyif.py"),
        str(WORK / "missing.py"),
        str(WORK),
        "",
    ]
)
sizes = st.sampled_from(
    [
        "4x3",
        "1x1",
        "2x5",
        "0x0",
        "-5x10",
        "10x-5",
        "abc",
        "4x",
        "x4",
        "4*4",
        " 3x3 ",
        "100000x100000",
    ]
)
params_files = st.sampled_from(
    [str(WORK / f"{name}.json") for name in PARAM_FILES] + [str(WORK / "missing.json"), str(WORK)]
)
numbers = st.sampled_from(["0", "1", "-1", "nan", "inf", "1e9", "abc", "0.5", "4294967296"])
backends = st.sampled_from(["jax", "numpy", "glsl", ""])


def _outputs(suffix: str):
    return st.sampled_from(
        [
            str(WORK / f"out{suffix}"),
            str(WORK / "out.txt"),
            str(WORK / "no" / "such" / f"dir{suffix}"),
            str(WORK),
            "-",
        ]
    )


@st.composite
def command_lines(draw) -> list[str]:
    command = draw(st.sampled_from(["list", "info", "render", "grad-map", "export", "bogus"]))
    argv = [command]
    if command in ("info", "render", "grad-map", "export"):
        argv.append(draw(shaders))
    options: list[list[str]] = []
    if command in ("render", "grad-map"):
        options += [
            ["--size", draw(sizes)],
            ["--backend", draw(backends)],
            ["-o", draw(_outputs(".png"))],
            ["--params", draw(params_files)],
        ]
    if command == "render":
        options += [["--seed", draw(numbers)], ["--scale", draw(numbers)], ["--check"]]
        options += [["--max-memory", draw(st.sampled_from(["1G", "1K", "0", "lots"]))]]
        options += [["--smooth", draw(params_files)]]
    if command == "grad-map":
        options += [
            ["--param", draw(st.sampled_from(["r", "cx", "color", "nope", "a"]))],
            ["--method", draw(st.sampled_from(["ad", "adelta", "fd", "magic"]))],
            ["--component", draw(numbers)],
            ["--step", draw(numbers)],
        ]
    if command == "export":
        options += [
            [draw(st.sampled_from(["--glsl", "--gif"]))],
            ["--flavour", draw(st.sampled_from(["shadertoy", "es300", "hlsl"]))],
            ["-o", draw(_outputs(".glsl"))],
            ["--params", draw(params_files)],
        ]
    if command == "info":
        options += [["--dump-after", draw(st.sampled_from(["trace", "ad", "nothing"]))]]
    chosen = draw(st.lists(st.sampled_from(range(len(options))), unique=True)) if options else []
    for i in chosen:
        argv += options[i]
    return argv


def run_in_process(argv: list[str]) -> tuple[int, str]:
    """main(argv) run in WORK (outputs without -o land there, not in the checkout)."""
    out, err = io.StringIO(), io.StringIO()
    with (
        contextlib.chdir(WORK),
        contextlib.redirect_stdout(out),
        contextlib.redirect_stderr(err),
    ):
        code = main(argv)
    return code, err.getvalue()


@settings(
    max_examples=150,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
    database=None,
)
@given(command_lines())
def test_no_command_line_ends_in_a_traceback(argv):
    code, err = run_in_process(argv)  # an exception escaping main fails the test
    assert code in ALLOWED_EXITS, (argv, code, err)
    assert "Traceback" not in err, (argv, err)
    if code == 2:  # said why: `dirax: error: ...`, or argparse's `dirax CMD: error: ...`
        assert "dirax: error: " in err or ": error: " in err, (argv, err)


def test_known_bad_lines_through_a_subprocess():
    """The real entry point: a signal (a negative return code) or a traceback would show here
    even where in-process runs catch them."""
    lines = [
        ["render", "circle", "--size", "100000x100000", "-o", str(WORK / "a.png")],
        ["render", "circle", "--size", "-5x10", "--params", str(WORK / "truncated.json")],
    ]
    for argv in lines:
        done = subprocess.run(
            [sys.executable, "-m", "dirax.cli", *argv],
            capture_output=True,
            text=True,
            timeout=120,
            env={"PYTHONPATH": SRC, "PATH": "/usr/bin:/bin", "JAX_PLATFORMS": "cpu"},
            cwd=WORK,
        )
        assert done.returncode == 2, (argv, done.returncode, done.stderr)
        assert done.stderr.startswith("dirax: error:") and "Traceback" not in done.stderr
