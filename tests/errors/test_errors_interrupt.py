"""Ctrl-C and SIGTERM while `dirax fit` compiles its step: one line on stderr, exit 130
(SIGINT) or 143 (SIGTERM), no traceback, no crash, and the folder as it was: nothing written
into a fresh one, an existing checkpoint untouched. Real signals to a real `python -m
dirax.cli fit`, sent once it has printed its compile message (the compile takes seconds,
the signal arrives in milliseconds)."""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

import dirax
import dirax.optimize.session as session
from dirax.optimize import checkpoint
from dirax.optimize.images import save_png
from dirax.optimize.space import resampled
from dirax.shaders import circle

SIZE = (16, 16)
FIT = ["--size", "16x16", "--restarts", "2", "--iters", "40", "--seed", "1"]
SRC = str(Path(dirax.__file__).resolve().parents[1])


@pytest.fixture(scope="module")
def target(tmp_path_factory):
    path = tmp_path_factory.mktemp("interrupt") / "disk.png"
    save_png(path, resampled(circle, SIZE).render(*SIZE, {"cx": 120.0, "r": 50.0}))
    return path


def _fit_until_compiling(arguments, signum):
    """Run `dirax fit ARGUMENTS`, send `signum` once it says it compiles; (status, stdout
    lines, stderr)."""
    env = dict(os.environ, PYTHONPATH=SRC, JAX_PLATFORMS="cpu")
    process = subprocess.Popen(
        [sys.executable, "-m", "dirax.cli", "fit", *arguments],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    seen = []
    assert process.stdout is not None
    for line in process.stdout:  # blocks until the fit prints (its messages are flushed)
        seen.append(line)
        if "compiling one batched step" in line:
            process.send_signal(signum)
            break
    rest, err = process.communicate(timeout=120)
    assert any("compiling one batched step" in line for line in seen), (seen, err)
    return process.returncode, seen + rest.splitlines(keepends=True), err


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_ctrl_c_while_compiling_exits_130_with_one_line(target, tmp_path):
    out = tmp_path / "fresh"
    status, stdout, stderr = _fit_until_compiling(
        ["circle", "--target", str(target), "--out", str(out), *FIT], signal.SIGINT
    )
    assert status == 130, stderr  # not -2 (killed by the signal), not -11 (a crash)
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith("dirax: interrupted by Ctrl-C (SIGINT) while compiling")
    assert "nothing was written" in lines[0]
    assert "Traceback" not in stderr + "".join(stdout)
    assert not out.exists() or not any(out.iterdir())  # nothing, not even a .tmp


def test_sigterm_while_compiling_a_resume_leaves_the_checkpoint(target, tmp_path):
    out = tmp_path / "cut"
    cheap = dict(method="ad", random_variables=False, prune=False, result_supersample=1)
    settings = dict(size=SIZE, restarts=2, iters=40, seed=1, progress=False, **cheap)
    session.fit(circle, target, out=out, **settings)  # a finished fit with its checkpoint
    before = {p.name: _digest(p) for p in out.iterdir()}
    resume = ["--resume", str(out), "--method", "ad", "--no-random", "--no-prune"]
    status, stdout, stderr = _fit_until_compiling(
        ["circle", "--target", str(target), *resume, *FIT], signal.SIGTERM
    )
    assert status == 143, stderr  # 128 + SIGTERM, as a shell reports it
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith("dirax: interrupted by SIGTERM while compiling")
    assert f"--resume {out}" in lines[0] and checkpoint.CHECKPOINT in lines[0]
    assert "Traceback" not in stderr + "".join(stdout)
    assert {p.name: _digest(p) for p in out.iterdir()} == before  # untouched, no .tmp


def test_a_write_holds_the_signal_until_it_is_done():
    from dirax.optimize import interrupts

    done = []
    with interrupts.abandonable("compiling"):
        assert interrupts.abandon_note() == "compiling"
        with pytest.raises(KeyboardInterrupt), interrupts.held():
            assert interrupts.abandon_note() is None  # a write: never end at once
            # raise(), not kill(): kill() may hand the signal to another thread (JAX's),
            # which under load can trip Python's flag only after the block has ended
            signal.raise_signal(signal.SIGINT)
            done.append("written")  # reached: the signal waited
        assert done == ["written"]
    assert interrupts.abandon_note() is None
