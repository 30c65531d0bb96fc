"""Bad input to `dirax learn`: checkpoints from another program or trace layout, a folder that
holds a run already, settings that cannot work. Each is refused before any work, with a
message that says what to do, and the files the user has are left as they were."""

from __future__ import annotations

import pytest

from dirax.cli.main import main
from dirax.errors import LearnError
from dirax.learn import checkpoint
from dirax.learn.denoise import DenoiseConfig, _expected, _layout
from dirax.shaders import circle, mandelbrot


def _fake_checkpoint(folder, program, config: DenoiseConfig) -> bytes:
    """A checkpoint whose meta says it was trained on `program` under `config`."""
    folder.mkdir(parents=True, exist_ok=True)
    layout = _layout(program, config, folder)
    checkpoint.save(folder, {**_expected(program, layout, config), "step": 1, "models": {}}, {})
    return (folder / checkpoint.CHECKPOINT).read_bytes()


def _denoise(shader, out, *extra):
    return main(["learn", "denoise", shader, "--size", "8", "--out", str(out), *extra])


def test_checkpoint_of_another_program_is_refused(tmp_path, capsys):
    saved = _fake_checkpoint(tmp_path / "run", circle, DenoiseConfig(size=8))
    assert _denoise("mandelbrot", tmp_path / "run", "--resume") == 2
    err = capsys.readouterr().err
    assert "trained on program 'circle'" in err and "not on 'mandelbrot'" in err
    assert (tmp_path / "run" / checkpoint.CHECKPOINT).read_bytes() == saved


def test_checkpoint_of_another_trace_layout_is_refused(tmp_path, capsys):
    _fake_checkpoint(tmp_path / "run", mandelbrot, DenoiseConfig(size=8, target=50))
    assert _denoise("mandelbrot", tmp_path / "run", "--resume") == 2
    assert "another trace layout" in capsys.readouterr().err


def test_checkpoint_of_the_colour_only_layout_is_refused_for_the_trace(tmp_path):
    _fake_checkpoint(tmp_path / "run", mandelbrot, DenoiseConfig(size=8, features="program"))
    with pytest.raises(LearnError, match="another trace layout"):
        checkpoint.load(
            tmp_path / "run",
            _expected(
                mandelbrot,
                _layout(mandelbrot, DenoiseConfig(size=8), tmp_path),
                DenoiseConfig(size=8),
            ),
        )


def test_checkpoint_of_another_tile_size_is_refused(tmp_path, capsys):
    _fake_checkpoint(tmp_path / "run", mandelbrot, DenoiseConfig(size=16))
    assert _denoise("mandelbrot", tmp_path / "run", "--resume") == 2
    assert "size 16, this run 8" in capsys.readouterr().err


def test_a_folder_with_a_run_is_not_overwritten(tmp_path, capsys):
    saved = _fake_checkpoint(tmp_path / "run", mandelbrot, DenoiseConfig(size=8))
    assert _denoise("mandelbrot", tmp_path / "run") == 2
    err = capsys.readouterr().err
    assert "already holds" in err and "dirax learn does not overwrite it" in err
    assert f"continue it with --resume {tmp_path / 'run'}" in err and "--force" in err
    assert (tmp_path / "run" / checkpoint.CHECKPOINT).read_bytes() == saved


def test_resume_without_a_checkpoint(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert _denoise("mandelbrot", tmp_path / "empty", "--resume") == 2
    assert "no checkpoint" in capsys.readouterr().err
    assert list((tmp_path / "empty").iterdir()) == []


def test_resume_without_a_folder(tmp_path, capsys):
    assert _denoise("mandelbrot", tmp_path / "none", "--resume") == 2
    err = capsys.readouterr().err
    assert "there is no such folder" in err and "start a new run with --out" in err
    assert not (tmp_path / "none").exists()


def test_a_file_that_is_not_a_checkpoint(tmp_path, capsys):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / checkpoint.CHECKPOINT).write_bytes(b"not an npz")
    assert _denoise("mandelbrot", tmp_path / "run", "--resume") == 2
    assert "is not a dirax learn checkpoint" in capsys.readouterr().err


@pytest.mark.parametrize("flag", ["--steps", "--spp", "--train-tiles", "--batch", "--width"])
def test_counts_below_one(tmp_path, capsys, flag):
    assert _denoise("mandelbrot", tmp_path / "run", flag, "0") == 2
    assert f"{flag} must be at least 1" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()
