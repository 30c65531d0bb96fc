"""A run never overwrites another (issue 14 item 1): `fit`, `compare`, `fit-sequence` and
`smooth` refuse an --out folder that holds an earlier run (exit 2, naming --resume where it
applies, --force and another folder); with --force the old files go only once the new run
writes, and a run that ends before writing leaves them as they were. One real fit (a few
iterations at 8x8); everything else is refused or stopped before the compile."""

from __future__ import annotations

import errno
import json
import os

import numpy as np
import pytest

import dirax.optimize.session as session
from dirax.cli.main import main
from dirax.errors import OutputError
from dirax.optimize import compare, rundir
from dirax.optimize.images import save_png

FIT = ["--size", "8x8", "--restarts", "1", "--iters", "3", "--quiet"]


@pytest.fixture(scope="module")
def target(tmp_path_factory):
    path = tmp_path_factory.mktemp("target") / "t.png"
    save_png(path, np.random.default_rng(0).random((8, 8, 3)))
    return path


# what each command leaves behind (the names are what matters: contents are placeholders)
EARLIER = {
    "fit": {"checkpoint.npz": b"PK fake", "params.json": b'{"r": 3}', "summary.json": b"{}"},
    "interrupted fit": {"checkpoint.npz": b"PK only a checkpoint"},
    "compare": {"compare.json": b"{}", "table.md": b"| Ours |", "ours/params.json": b"{}"},
    "fit-sequence": {"sequence.json": b"{}", "strip.png": b"png", "keyframe_00/params.json": b""},
    "smooth": {"front.json": b"{}", "variant_00.json": b"{}", "cache/truth_x.npy": b"x"},
}


def make_run(folder, kind):
    runs = {"synth-fit": SYNTH_RUN, "learn": LEARN_RUN}
    for name, data in runs.get(kind, EARLIER.get(kind, {})).items():
        path = folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
    (folder / "notes.txt").write_bytes(b"the user's own file")
    return snapshot(folder)


def snapshot(folder) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def command(name, target, folder):
    if name == "fit":
        return ["fit", "circle", "--target", str(target), *FIT, "--out", str(folder)]
    if name == "compare":
        return ["compare", "circle", "--target", str(target), *FIT, "--out", str(folder)]
    if name == "fit-sequence":
        return ["fit-sequence", "rope", "--targets", str(target.parent), "--out", str(folder)]
    return ["smooth", "circle", "--tune", "1s", "--quiet", "--out", str(folder)]


def refused(capsys, argv) -> str:
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("dirax: error: ") and "Traceback" not in err
    return err


@pytest.mark.parametrize("earlier", sorted(EARLIER))
@pytest.mark.parametrize("name", ["fit", "compare", "fit-sequence", "smooth"])
def test_a_folder_holding_a_run_is_refused_and_kept(capsys, tmp_path, target, name, earlier):
    folder = tmp_path / "run"
    before = make_run(folder, earlier)
    err = refused(capsys, command(name, target, folder))
    assert f"--out {folder} already holds" in err and f"dirax {name} does not overwrite" in err
    assert "--force" in err and "another --out folder" in err
    resumable = name == "fit" and "checkpoint.npz" in EARLIER[earlier]
    assert (f"--resume {folder}" in err) == resumable
    assert snapshot(folder) == before


def test_the_refusal_says_what_the_folder_holds(capsys, tmp_path, target):
    folder = tmp_path / "run"
    make_run(folder, "compare")
    err = refused(capsys, command("fit", target, folder))
    assert "a compare run (compare.json, ours/, table.md)" in err


def test_user_files_alone_are_no_run(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    (tmp_path / "cache").mkdir()  # a smooth run's ground-truth cache is no result to lose
    assert rundir.run_entries(tmp_path) == []
    with rundir.claim(tmp_path, "fit") as folder:
        assert folder == tmp_path


def test_force_and_resume_together_are_refused(capsys, tmp_path, target):
    folder = tmp_path / "run"
    make_run(folder, "fit")
    argv = ["fit", "circle", "--target", str(target), *FIT, "--resume", str(folder), "--force"]
    assert "give one of them" in refused(capsys, argv)


def test_force_keeps_the_old_run_until_the_first_write(tmp_path):
    before = make_run(tmp_path, "compare")
    with rundir.claim(tmp_path, "fit", force=True):
        assert snapshot(tmp_path) == before  # the work runs: nothing moved yet
        rundir.write_text(tmp_path / "params.json", "{}")  # the new run's first file
        left = snapshot(tmp_path)
    assert left == {"notes.txt": b"the user's own file", "params.json": b"{}"}
    assert not list(tmp_path.glob(rundir.ASIDE_PREFIX + "*"))


def test_force_then_a_failed_first_write_puts_the_old_run_back(tmp_path, monkeypatch):
    before = make_run(tmp_path, "fit-sequence")

    def full_disk(path):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    with rundir.claim(tmp_path, "fit-sequence", force=True):
        monkeypatch.setattr(rundir, "_open_tmp", full_disk)
        rundir.before_write(tmp_path)  # a writer starts: the old run is moved aside
        (tmp_path / "keyframe_00").mkdir()  # and makes its first folder
        with pytest.raises(OutputError, match="the disk is full"):
            rundir.write_text(tmp_path / "keyframe_00" / "params.json", "{}")
        assert snapshot(tmp_path) == before  # back at once, not only when the claim ends
    assert snapshot(tmp_path) == before
    assert not list(tmp_path.glob(rundir.ASIDE_PREFIX + "*"))


@pytest.mark.parametrize("stop", [KeyboardInterrupt, OutputError])
def test_force_then_a_stop_before_writing_loses_nothing(tmp_path, stop):
    before = make_run(tmp_path, "fit")
    with pytest.raises(stop), rundir.claim(tmp_path, "fit", force=True):
        raise stop
    rundir.before_write(tmp_path)  # the claim is over: a later write replaces nothing
    assert snapshot(tmp_path) == before


def test_force_with_ctrl_c_while_compiling_keeps_the_old_fit(tmp_path, target, monkeypatch):
    folder = tmp_path / "run"
    before = make_run(folder, "fit")

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt  # Ctrl-C while XLA compiles the step

    monkeypatch.setattr(session, "compile_step", interrupted)
    assert main([*command("fit", target, folder), "--force"]) == 130  # main catches it
    assert snapshot(folder) == before


def test_force_with_a_bad_target_keeps_the_old_run(capsys, tmp_path):
    folder = tmp_path / "run"
    before = make_run(folder, "compare")
    (tmp_path / "bad.png").write_text("not an image")
    argv = ["fit", "circle", "--target", str(tmp_path / "bad.png"), *FIT, "--out", str(folder)]
    assert "not an image" in refused(capsys, [*argv, "--force"])
    assert snapshot(folder) == before


def test_a_failed_run_leaves_no_empty_folder(capsys, tmp_path):
    (tmp_path / "bad.png").write_text("not an image")
    folder = tmp_path / "new" / "run"
    argv = ["fit", "circle", "--target", str(tmp_path / "bad.png"), *FIT, "--out", str(folder)]
    refused(capsys, argv)
    assert not (tmp_path / "new").exists()


def test_force_replaces_another_run_with_a_fit(capsys, tmp_path, target):
    folder = tmp_path / "run"
    make_run(folder, "compare")
    assert main([*command("fit", target, folder), "--force"]) == 0
    left = sorted(snapshot(folder))
    assert left == sorted(["checkpoint.npz", *rundir.FIT_FILES, "notes.txt"])
    assert json.loads((folder / "params.json").read_text()).keys() >= {"cx", "cy", "r"}
    # and now the folder holds a fit: a second fresh fit is refused, naming --resume
    assert f"--resume {folder}" in refused(capsys, command("fit", target, folder))


def test_a_crash_while_moving_aside_is_still_a_run(capsys, tmp_path, target):
    aside = tmp_path / f"{rundir.ASIDE_PREFIX}123"
    aside.mkdir()
    (aside / "params.json").write_text("{}")
    assert rundir.run_entries(tmp_path) == [aside]
    err = refused(capsys, command("fit", target, tmp_path))
    assert "--force" in err and f"{aside.name} holds an earlier run" in err


def test_the_compare_method_folders_are_known():
    assert set(rundir.COMPARE_METHODS) == set(compare.METHODS)


# --- dirax synth-fit: the same run folders (the toy synth of tests/audio/toy.py) --------------

# what a synth-fit leaves behind (kept out of EARLIER: the image commands' tests iterate it)
SYNTH_RUN = {
    "best.wav": b"RIFF fake",
    "best_2.wav": b"RIFF fake",
    "spectrograms.png": b"png",
    "params.json": b"{}",
    "summary.json": b"{}",
    "checkpoint.npz": b"PK fake",
}


@pytest.fixture(scope="module")
def sound(tmp_path_factory):
    import soundfile

    from tests.audio import toy

    path = tmp_path_factory.mktemp("sound") / "t.wav"
    soundfile.write(str(path), toy.target(2400), toy.RATE, subtype="PCM_16")
    return path


def synth_fit(sound, folder, *extra):
    from tests.audio import toy

    toy_file = toy.__file__
    return [
        "synth-fit",
        f"{toy_file}:square_tone",
        "--target",
        str(sound),
        "--restarts",
        "2",
        "--iters",
        "3",
        "--quiet",
        "--out",
        str(folder),
        *extra,
    ]


@pytest.fixture
def no_fit(monkeypatch):
    """The synth fit replaced by a failing stub: a refusal must come before any compile."""
    import dirax.audio.matching as matching

    def never(*args, **kwargs):
        raise AssertionError("the fit started")

    monkeypatch.setattr(matching, "fit", never)


@pytest.mark.parametrize("earlier", ["fit", "interrupted fit", "compare", "synth-fit"])
def test_synth_fit_refuses_a_folder_holding_a_run(capsys, tmp_path, sound, no_fit, earlier):
    folder = tmp_path / "run"
    before = make_run(folder, earlier)
    err = refused(capsys, synth_fit(sound, folder))
    assert f"--out {folder} already holds" in err and "dirax synth-fit does not overwrite" in err
    assert "--force" in err and "another --out folder" in err
    # --resume where synth-fit can continue the folder: its own run, or a checkpoint alone
    assert (f"--resume {folder}" in err) == (earlier in ("synth-fit", "interrupted fit"))
    assert snapshot(folder) == before


def test_synth_fit_refuses_an_out_that_is_a_file(capsys, tmp_path, sound, no_fit):
    path = tmp_path / "taken"
    path.write_text("mine")
    assert "it is a file, not a folder" in refused(capsys, synth_fit(sound, path))
    assert path.read_text() == "mine"


def test_synth_fit_interrupted_says_so_on_stderr_and_keeps_the_old_run(
    capsys, tmp_path, sound, monkeypatch
):
    import dirax.audio.matching as matching

    def interrupted(*args, **kwargs):
        raise matching.AudioFitInterrupted("fit interrupted at iteration 0; nothing kept")

    monkeypatch.setattr(matching, "fit", interrupted)
    folder = tmp_path / "run"
    before = make_run(folder, "fit")
    assert main(synth_fit(sound, folder, "--force")) == 130
    printed = capsys.readouterr()
    assert printed.err == "dirax: fit interrupted at iteration 0; nothing kept\n"
    assert "interrupted" not in printed.out
    assert snapshot(folder) == before  # the --force run wrote nothing: nothing was replaced


def test_synth_fit_force_replaces_a_fit(capsys, tmp_path, sound, target):
    folder = tmp_path / "run"
    make_run(folder, "fit")
    assert main(synth_fit(sound, folder, "--force")) == 0
    left = snapshot(folder)
    written = {"checkpoint.npz", "best.wav", *rundir.SYNTH_FIT_FILES[2:], "notes.txt"}
    assert set(left) - {"best_2.wav"} == written  # best_2.wav when two results are selected
    assert b'"samples"' in left["params.json"]  # the synth fit's, not the old fit's
    assert not list(folder.glob(rundir.ASIDE_PREFIX + "*"))
    assert rundir.run_kind(folder).command == "synth-fit"
    capsys.readouterr()
    # now a fresh synth-fit is refused naming --resume, and an image fit names no --resume
    assert f"--resume {folder}" in refused(capsys, synth_fit(sound, folder))
    err = refused(capsys, command("fit", target, folder))
    assert "a synth-fit run" in err and "--resume" not in err


# --- dirax learn denoise: the same run folders --------------------------------------------------

# what a learn run leaves behind (kept out of EARLIER, as SYNTH_RUN)
LEARN_RUN = {
    "checkpoint.npz": b"PK fake",
    "whitening.npz": b"PK fake",
    "summary.json": b"{}",
    "compare.png": b"png",
    "curves.png": b"png",
}


def learn(folder, *extra):
    argv = ["learn", "denoise", "mandelbrot", "--size", "8", "--steps", "2"]
    return [*argv, "--out", str(folder), *extra]


@pytest.fixture
def no_learning(monkeypatch):
    """The training replaced by a failing stub: a refusal must come before any render."""
    import dirax.learn.denoise as denoise

    def never(*args, **kwargs):
        raise AssertionError("the learn run started")

    monkeypatch.setattr(denoise, "learn_denoise", never)


@pytest.mark.parametrize("earlier", ["fit", "interrupted fit", "learn", "synth-fit", "compare"])
def test_learn_refuses_a_folder_holding_a_run(capsys, tmp_path, no_learning, earlier):
    folder = tmp_path / "run"
    before = make_run(folder, earlier)
    err = refused(capsys, learn(folder))
    assert f"--out {folder} already holds" in err and "dirax learn does not overwrite" in err
    assert "--force" in err and "another --out folder" in err
    # --resume where learn can continue the folder: its own run, or a checkpoint alone
    assert (f"--resume {folder}" in err) == (earlier in ("learn", "interrupted fit"))
    assert snapshot(folder) == before


def test_a_learn_run_is_told_apart_from_a_fit(capsys, tmp_path, target):
    folder = tmp_path / "run"
    before = make_run(folder, "learn")
    assert rundir.run_kind(folder).command == "learn"
    err = refused(capsys, command("fit", target, folder))
    assert "a learn run" in err and "--resume" not in err and "--force" in err
    assert snapshot(folder) == before


def test_learn_refuses_an_out_that_is_a_file(capsys, tmp_path, no_learning):
    path = tmp_path / "taken"
    path.write_text("mine")
    assert "it is a file, not a folder" in refused(capsys, learn(path))
    assert path.read_text() == "mine"


def test_learn_force_keeps_the_old_run_when_it_stops_before_writing(capsys, tmp_path, no_learning):
    folder = tmp_path / "run"
    before = make_run(folder, "fit")
    with pytest.raises(AssertionError, match="the learn run started"):
        main([*learn(folder), "--force"])
    assert snapshot(folder) == before
    assert not list(folder.glob(rundir.ASIDE_PREFIX + "*"))


def test_learn_force_replaces_at_the_first_write(tmp_path):
    """The learn writers go through rundir: the first file of a --force run moves the old
    run's entries out, and they are gone once it is complete."""
    from dirax.learn import report

    folder = tmp_path / "run"
    make_run(folder, "fit")
    with rundir.claim(folder, "learn", force=True):
        assert (folder / "params.json").is_file()  # nothing moved at the claim
        report.write_summary(folder, {"trace": {"psnr": 1.0}})
    left = snapshot(folder)
    assert set(left) == {"summary.json", "notes.txt"}
    assert b'"trace"' in left["summary.json"]
