"""dx.fit end to end: the output files, checkpoints, resuming after Ctrl-C, and bad input
that must not destroy what the user had."""

from __future__ import annotations

import json
import os
import signal

import numpy as np
import pytest

import dirax.optimize.session as session
from dirax.cli.main import main
from dirax.errors import FitError
from dirax.optimize import checkpoint
from dirax.optimize.images import read_image, save_png
from dirax.optimize.report import FILES
from dirax.optimize.space import resampled
from dirax.shaders import circle

SIZE = (32, 32)
TRUTH = {"cx": 120.0, "cy": 136.0, "r": 52.0, "color": (0.2, 0.6, 0.9)}
SETTINGS = dict(restarts=3, iters=120, seed=5, progress=False)


@pytest.fixture(scope="module")
def target_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("target") / "disk.png"
    save_png(path, resampled(circle, SIZE).render(*SIZE, TRUTH))
    return path


def test_fit_writes_every_output_and_params_render_back(target_file, tmp_path, capsys):
    out = tmp_path / "fit"
    result = session.fit(circle, target_file, out=out, **SETTINGS)
    for name in FILES:
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    assert (out / checkpoint.CHECKPOINT).is_file()
    params = json.loads((out / "params.json").read_text())
    assert set(params) == {"cx", "cy", "r", "color"}  # clean: no noise scales
    summary = json.loads((out / "summary.json").read_text())
    assert summary["best_mse"] == pytest.approx(result.mse)
    assert summary["success"]["restarts"] == 3
    compare = read_image(out / "compare.png")
    assert compare.shape == (32, 4 * 32 + 3 * 4, 3)
    rows = (out / "history.csv").read_text().splitlines()
    assert rows[0].startswith("iteration,restart,time_s")
    assert len(rows) - 1 == int(np.isfinite(result.errors).sum())
    # the parameters render back through the CLI, at the program's own layout
    png = tmp_path / "again.png"
    assert main(["render", "circle", "--params", str(out / "params.json"), "-o", str(png)]) == 0
    again = read_image(png)
    assert again.shape == (256, 256, 3)


def test_interrupt_then_resume_matches_an_uninterrupted_fit(target_file, tmp_path, monkeypatch):
    whole = session.fit(circle, target_file, out=tmp_path / "whole", **SETTINGS)
    real = session.run_loop

    def interrupt_at_40(objective, state, progress, saver, log, stop, step):
        def show(s, loss, mse):
            progress(s, loss, mse)
            if s.iteration == 40:
                os.kill(os.getpid(), signal.SIGINT)  # a real Ctrl-C

        return real(objective, state, show, saver, log, stop, step)

    monkeypatch.setattr(session, "run_loop", interrupt_at_40)
    out = tmp_path / "cut"
    with pytest.raises(session.FitInterrupted, match="--resume"):
        session.fit(circle, target_file, out=out, **SETTINGS)
    assert checkpoint.load(out, _fingerprint(target_file)).iteration == 40
    monkeypatch.setattr(session, "run_loop", real)
    resumed = session.fit(circle, target_file, out=out, resume=True, **SETTINGS)
    assert len(resumed.history["iteration"]) == len(whole.history["iteration"])
    np.testing.assert_allclose(resumed.errors, whole.errors, rtol=1e-6)
    assert resumed.params == whole.params


def _fingerprint(target_file):
    config = session.FitConfig(size=SIZE, iters=120, restarts=3, seed=5)
    target = read_image(target_file)
    return session._fingerprint(circle, target, config)


def test_a_corrupt_checkpoint_is_reported_and_left_untouched(target_file, tmp_path):
    out = tmp_path / "bad"
    out.mkdir()
    broken = out / checkpoint.CHECKPOINT
    broken.write_bytes(b"PK\x03\x04 not really a zip")
    before = broken.read_bytes()
    with pytest.raises(FitError, match="corrupt.*left untouched"):
        session.fit(circle, target_file, out=out, resume=True, **SETTINGS)
    assert broken.read_bytes() == before


def test_resuming_with_other_settings_is_refused(target_file, tmp_path):
    out = tmp_path / "a"
    session.fit(circle, target_file, out=out, **{**SETTINGS, "iters": 20})
    with pytest.raises(FitError, match="different fit.*restarts"):
        session.fit(circle, target_file, out=out, resume=True, **{**SETTINGS, "restarts": 2})
    with pytest.raises(FitError, match="no checkpoint.npz"):
        session.fit(circle, target_file, out=tmp_path / "none", resume=True, **SETTINGS)


def test_cli_fit_bad_input_exits_2_with_a_message(tmp_path, capsys):
    (tmp_path / "notes.png").write_text("not an image")
    assert main(["fit", "circle", "--target", str(tmp_path / "notes.png")]) == 2
    assert "not an image" in capsys.readouterr().err
    good = tmp_path / "g.png"
    save_png(good, np.zeros((8, 8, 3)))
    assert main(["fit", "circle", "--target", str(good), "--restarts", "0"]) == 2
    assert "restarts must be at least 1" in capsys.readouterr().err


def test_cli_fit_runs_and_reports(target_file, tmp_path, capsys):
    out = tmp_path / "cli"
    args = ["fit", "circle", "--target", str(target_file), "--out", str(out), "--quiet"]
    assert main([*args, "--restarts", "2", "--iters", "40"]) == 0
    text = capsys.readouterr().out
    assert "PSNR" in text and "params.json" in text
