"""Checkpoints and output paths are checked before work starts (issue 14 item 6): a resume
from an empty, foreign or hand-edited checkpoint, and an --out that is a file, read-only or on
a full disk, end in `dirax: error:` naming the path (exit 2) before the step is compiled; a
write that fails later removes its temporary file and leaves the old one as it was.

One real fit (3 iterations at 8x8) makes the checkpoint every case edits; the step's compile
is replaced by a function that fails the test, so "before the compile" is checked, not hoped."""

from __future__ import annotations

import errno
import io
import json
import os
import shutil

import numpy as np
import pytest

import dirax.optimize.session as session
from dirax.cli.main import main
from dirax.optimize import checkpoint, rundir
from dirax.optimize.images import save_png

FIT = ["--size", "8x8", "--restarts", "1", "--iters", "3", "--quiet"]


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    """(target, folder of a finished fit with its checkpoint)."""
    root = tmp_path_factory.mktemp("fitted")
    target = root / "t.png"
    save_png(target, np.random.default_rng(0).random((8, 8, 3)))
    folder = root / "fit"
    assert main(["fit", "circle", "--target", str(target), *FIT, "--out", str(folder)]) == 0
    return target, folder


@pytest.fixture
def no_compile(monkeypatch):
    def compile_step(*args, **kwargs):
        raise AssertionError("the step was compiled before the bad input was found")

    monkeypatch.setattr(session, "compile_step", compile_step)


@pytest.fixture
def copy(fitted, tmp_path):
    target, folder = fitted
    dest = tmp_path / "fit"
    shutil.copytree(folder, dest)
    return target, dest


def resume(capsys, target, folder) -> str:
    code = main(["fit", "circle", "--target", str(target), *FIT, "--resume", str(folder)])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("dirax: error: ") and "Traceback" not in err
    return err


def arrays_of(path) -> dict:
    with np.load(path) as data:
        return {name: data[name] for name in data.files}


def rewrite(path, arrays=None, meta=None) -> bytes:
    """Save `arrays` (default: the checkpoint's own) with `meta` edited into its meta entry."""
    arrays = dict(arrays or arrays_of(path))
    if meta is not None:
        saved = json.loads(arrays["meta"].tobytes().decode())
        arrays["meta"] = np.frombuffer(json.dumps({**saved, **meta}).encode(), np.uint8)
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    path.write_bytes(buffer.getvalue())
    return buffer.getvalue()


def test_an_empty_checkpoint(capsys, copy, no_compile):
    target, folder = copy
    (folder / checkpoint.CHECKPOINT).write_bytes(b"")
    err = resume(capsys, target, folder)
    assert "checkpoint.npz is corrupt: it is empty (0 bytes)" in err and "left untouched" in err
    assert (folder / checkpoint.CHECKPOINT).read_bytes() == b""


def test_random_bytes(capsys, copy, no_compile):
    target, folder = copy
    data = np.random.default_rng(1).bytes(300)
    (folder / checkpoint.CHECKPOINT).write_bytes(data)
    err = resume(capsys, target, folder)
    assert "is not an .npz archive" in err and "pickle" not in err
    assert (folder / checkpoint.CHECKPOINT).read_bytes() == data


def _drop(arrays, name):
    return {k: v for k, v in arrays.items() if k != name}


EDITS = {
    "u has a value less": (lambda a: {**a, "u": a["u"][:, :-1]}, "'u' has shape (1, 8)"),
    "u of another restart count": (
        lambda a: {**a, "u": np.concatenate([a["u"], a["u"]])},
        "'u' has shape (2, 9), this fit builds (1, 9)",
    ),
    "u as text": (lambda a: {**a, "u": a["u"].astype(str)}, "'u' must hold floating-point"),
    "status out of range": (lambda a: {**a, "status": a["status"] + 7}, "'status' must hold 0"),
    "best_mse missing": (lambda a: _drop(a, "best_mse"), "the array 'best_mse' is missing"),
    "an optimizer leaf reshaped": (
        lambda a: {**a, "opt_1": a["opt_1"].reshape(-1)},
        "'opt_1' has shape (9,), this fit builds (1, 9)",
    ),
    "history cut short": (
        lambda a: {**a, "history_mse": a["history_mse"][:1]},
        "'history_mse' has shape (1, 1), this fit builds (3, 1)",
    ),
}


@pytest.mark.parametrize("case", sorted(EDITS))
def test_a_hand_edited_checkpoint(capsys, copy, no_compile, case):
    target, folder = copy
    path = folder / checkpoint.CHECKPOINT
    edit, message = EDITS[case]
    data = rewrite(path, edit(arrays_of(path)))
    err = resume(capsys, target, folder)
    assert "checkpoint.npz is corrupt: " in err and message in err
    assert path.read_bytes() == data


@pytest.mark.parametrize(
    ("meta", "message"),
    [
        ({"iteration": "3"}, "'iteration' must be an integer >= 0, got '3'"),
        ({"stage_iter": -1}, "'stage_iter' must be an integer >= 0"),
        ({"wall": None}, "'wall' must be a finite number of seconds"),
        ({"opt_leaves": 5}, "the array 'opt_3' is missing"),
        ({"fingerprint": None}, "its fingerprint (which fit wrote it) is missing"),
    ],
)
def test_a_hand_edited_meta_entry(capsys, copy, no_compile, meta, message):
    target, folder = copy
    rewrite(folder / checkpoint.CHECKPOINT, meta=meta)
    assert message in resume(capsys, target, folder)


def test_a_meta_entry_that_is_not_json(capsys, copy, no_compile):
    target, folder = copy
    path = folder / checkpoint.CHECKPOINT
    rewrite(path, {**arrays_of(path), "meta": np.frombuffer(b"{not json", np.uint8)})
    assert "its 'meta' entry is not JSON" in resume(capsys, target, folder)


def test_a_valid_checkpoint_passes_the_checks(fitted):
    """The checks pass a checkpoint the fit wrote (the resume tests of test_session run one)."""
    _, folder = fitted
    saved = json.loads(arrays_of(folder / checkpoint.CHECKPOINT)["meta"].tobytes().decode())
    state = checkpoint.load(folder, saved["fingerprint"])
    assert state.iteration == 3 and state.u.shape == (1, 9) and state.u.dtype == np.float32


# --- output paths ---------------------------------------------------------------------------


def fit_into(capsys, target, folder, *extra) -> str:
    code = main(["fit", "circle", "--target", str(target), *FIT, "--out", str(folder), *extra])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("dirax: error: ") and "Traceback" not in err
    return err


def test_out_is_a_file(capsys, fitted, tmp_path, no_compile):
    target, _ = fitted
    taken = tmp_path / "taken"
    taken.write_text("mine")
    assert f"--out {taken}: it is a file" in fit_into(capsys, target, taken)
    err = fit_into(capsys, target, taken / "below")
    assert f"a file is in the way at {taken}" in err
    assert taken.read_text() == "mine"


def failing_open(errnum, when=lambda path: True):
    """A `rundir._open_tmp` whose files take 10 bytes, then fail with `errnum` (when
    `when(path)`): a partial temporary file is on disk when the error comes."""
    real = rundir._open_tmp

    class Failing(io.FileIO):
        def write(self, data):
            super().write(bytes(data)[:10])
            raise OSError(errnum, os.strerror(errnum))

    def opener(path):
        return Failing(path, "wb") if when(path) else real(path)

    return opener


@pytest.mark.parametrize(
    ("errnum", "message"),
    [(errno.ENOSPC, "the disk is full"), (errno.EACCES, "permission denied")],
)
def test_an_unwritable_out_fails_before_the_compile(
    capsys, fitted, tmp_path, monkeypatch, no_compile, errnum, message
):
    target, _ = fitted
    monkeypatch.setattr(rundir, "_open_tmp", failing_open(errnum))
    folder = tmp_path / "new" / "fit"
    err = fit_into(capsys, target, folder)
    assert f"cannot write into {folder}: {message}" in err and "nothing was started" in err
    assert not (tmp_path / "new").exists()  # no folder, no probe left behind


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_read_only_out(capsys, fitted, tmp_path, no_compile):
    target, _ = fitted
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        assert f"cannot write into {folder}: permission denied" in fit_into(capsys, target, folder)
    finally:
        folder.chmod(0o755)


@pytest.mark.parametrize("name", ["summary.json", "result.png", "checkpoint.npz"])
def test_a_full_disk_after_the_loop(capsys, copy, monkeypatch, name):
    """The disk fills while the fit runs: the write of `name` fails at the end. The error
    names the file, no temporary file is left, and the last checkpoint is whole."""
    target, folder = copy
    before = (folder / checkpoint.CHECKPOINT).read_bytes()
    # the fit is finished, so --resume goes straight to the outputs: the step never runs
    monkeypatch.setattr(session, "compile_step", lambda *args, **kwargs: "never called")
    when = lambda path: path.name == name + rundir.TMP_SUFFIX  # noqa: E731
    monkeypatch.setattr(rundir, "_open_tmp", failing_open(errno.ENOSPC, when))
    err = resume(capsys, target, folder)
    assert f"cannot write {folder / name}: the disk is full" in err
    assert "no partial file was left" in err and "Free some space" in err
    assert not [p for p in folder.rglob("*") if ".tmp" in p.name]
    if name == checkpoint.CHECKPOINT:
        assert "the previous checkpoint there, if any, is unchanged" in err
        assert (folder / checkpoint.CHECKPOINT).read_bytes() == before
    saved = json.loads(arrays_of(folder / checkpoint.CHECKPOINT)["meta"].tobytes().decode())
    assert checkpoint.load(folder, saved["fingerprint"]).iteration == 3
