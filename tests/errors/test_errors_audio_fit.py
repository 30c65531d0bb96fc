"""Bad input to sound matching (issue 15): not audio, stereo, another rate, silence, too
short, NaN in a restart, an options file with an unknown key. Each says what to do; what the
user had is kept (stereo is mixed down and said, another rate resampled and said)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import soundfile

import dirax as dx
from dirax.audio import matching as audio_fit
from dirax.audio import wav
from dirax.cli.main import main
from dirax.errors import AudioError


def tone(rate=16000, seconds=0.3):
    t = np.arange(int(rate * seconds)) / rate
    return (0.4 * np.sin(2 * np.pi * 330 * t)).astype(np.float32)


def test_not_audio(tmp_path):
    bad = tmp_path / "notes.wav"
    bad.write_text("this is not a sound")
    with pytest.raises(AudioError, match="not a sound file .*give a WAV"):
        wav.load_target(bad)
    assert bad.read_text() == "this is not a sound"  # left as it was
    with pytest.raises(AudioError, match="does not exist"):
        wav.load_target(tmp_path / "missing.wav")


def test_stereo_is_mixed_down_and_said(tmp_path):
    path = tmp_path / "stereo.wav"
    left = tone()
    soundfile.write(str(path), np.stack([left, 0.5 * left], axis=1), 16000, subtype="FLOAT")
    target = wav.load_target(path)
    assert "2 channels; mixed down to mono" in target.notes[0]
    np.testing.assert_allclose(target.audio / target.gain, 0.75 * left, atol=1e-5)


def test_other_rate_is_resampled_and_said(tmp_path):
    path = tmp_path / "r22.wav"
    soundfile.write(str(path), tone(22050), 22050)
    target = wav.load_target(path, 16000)
    assert target.rate == 16000 and "at 22050 Hz; resampled to 16000 Hz" in target.notes[0]


def test_silence(tmp_path):
    path = tmp_path / "silent.wav"
    soundfile.write(str(path), np.zeros(8000, np.float32), 16000)
    with pytest.raises(AudioError, match="silent .*nothing to match"):
        wav.load_target(path)


def test_shorter_than_the_largest_window(tmp_path):
    path = tmp_path / "short.wav"
    soundfile.write(str(path), tone(seconds=0.05), 16000)
    with pytest.raises(AudioError, match="shorter than the largest STFT window .*pad"):
        wav.load_target(path)


@dx.program(params={"a": dx.param(1.0, lo=-1.0, hi=2.0)}, axes=("t",))
def log_tone(t, p):
    """NaN wherever a < 0: log of a negative number."""
    return dx.log(p.a) * dx.sin(t * 0.13)


def test_nan_in_a_restart_drops_it_and_says_so():
    target = np.asarray(log_tone.render(shape=(2048,), params={"a": 1.5}), np.float32)
    messages = []
    result = audio_fit.fit(
        log_tone,
        target,
        rate=16000,
        restarts=3,
        iters=6,
        init=[{"a": 1.2}, {"a": -0.5}],
        windows=(512,),
        progress=False,
        log=messages.append,
        early_termination=False,
    )
    assert result.status[1] == "dropped" and result.status[0] == "finished"
    assert 1 not in result.selected
    assert any(
        "restart 1 dropped at iteration 0" in m and "other restarts go on" in m for m in messages
    )
    with pytest.raises(AudioError, match="every restart's loss went non-finite"):
        audio_fit.fit(
            log_tone,
            target,
            rate=16000,
            restarts=2,
            iters=3,
            init={"a": -0.5},
            windows=(512,),
            progress=False,
        )


def test_options_file_with_an_unknown_key(tmp_path, capsys):
    options = tmp_path / "opts.json"
    options.write_text(json.dumps({"noise": True, "reverb": 0.3}))
    target = tmp_path / "t.wav"
    soundfile.write(str(target), tone(), 16000)
    out = tmp_path / "out"
    status = main(
        [
            "synth-fit",
            "fm",
            "--target",
            str(target),
            "--options",
            str(options),
            "--out",
            str(out),
            "--quiet",
        ]
    )
    assert status == 2
    err = capsys.readouterr().err
    assert "dirax: error:" in err and "reverb" in err and "noise" in err
    assert not out.exists()  # nothing ran, nothing written
    options.write_text("[1, 2]")
    assert main(["synth-fit", "fm", "--target", str(target), "--options", str(options)]) == 2
    assert "JSON object" in capsys.readouterr().err
