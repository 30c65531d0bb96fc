"""`dirax synth-fit` / `dirax synth-render` end to end on a toy program file (the FM synth's
compile is too slow for CI; the same code path serves both): outputs, --resume, render back."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import soundfile

from dirax.cli.main import main
from tests.audio import toy

TOY = Path(toy.__file__).resolve()


def test_synth_fit_resume_and_render(tmp_path, capsys):
    target = tmp_path / "target.wav"
    soundfile.write(str(target), toy.target(2400), toy.RATE, subtype="PCM_16")
    out = tmp_path / "fit"
    args = [
        "synth-fit",
        f"{TOY}:square_tone",
        "--target",
        str(target),
        "--restarts",
        "2",
        "--iters",
        "3",
        "--out",
        str(out),
        "--quiet",
    ]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "best restart" in printed and f"wrote {out / 'best.wav'}" in printed
    for name in (
        "best.wav",
        "params.json",
        "spectrograms.png",
        "convergence.png",
        "history.csv",
        "summary.json",
        "checkpoint.npz",
    ):
        assert (out / name).is_file(), name
    # --resume of a finished fit: nothing left to run, the same result again
    first = json.loads((out / "summary.json").read_text())
    resume = [
        "synth-fit",
        f"{TOY}:square_tone",
        "--target",
        str(target),
        "--restarts",
        "2",
        "--iters",
        "3",
        "--resume",
        str(out),
        "--quiet",
    ]
    assert main(resume) == 0
    again = json.loads((out / "summary.json").read_text())
    assert again["best_loss"] == first["best_loss"] and again["iterations"] == 3
    # another seed cannot resume this folder
    assert main([*resume, "--seed", "5"]) == 2
    assert "different fit" in capsys.readouterr().err
    wav = tmp_path / "again.wav"
    assert (
        main(
            [
                "synth-render",
                f"{TOY}:square_tone",
                "--params",
                str(out / "params.json"),
                "-o",
                str(wav),
            ]
        )
        == 0
    )
    rendered, rate = soundfile.read(str(wav))
    best, _ = soundfile.read(str(out / "best.wav"))
    assert rate == toy.RATE and len(rendered) == 2400
    # best.wav is at the target file's level; the render at the synth's own
    scale = np.max(np.abs(best)) / np.max(np.abs(rendered))
    np.testing.assert_allclose(rendered * scale, best, atol=2e-3)


def test_a_target_note_is_said_once(tmp_path, capsys, monkeypatch):
    from dirax.audio import matching
    from dirax.errors import AudioError

    def stop_after_the_notes(*args, **kwargs):
        raise AudioError("stopped by the test before compiling")

    monkeypatch.setattr(matching, "SynthModel", stop_after_the_notes)
    stereo = tmp_path / "stereo.wav"
    tone = toy.target(2400)
    soundfile.write(str(stereo), np.stack([tone, tone], axis=1), toy.RATE, subtype="PCM_16")
    args = ["synth-fit", f"{TOY}:square_tone", "--target", str(stereo), "--out"]
    assert main([*args, str(tmp_path / "fit")]) == 2
    printed = capsys.readouterr().out
    assert printed.count("mixed down to mono") == 1, printed
