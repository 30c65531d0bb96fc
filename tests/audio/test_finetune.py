"""The §4.4.5 finetune (spec §6.1 item 18, finetune mechanics) on the bundled xylophone (a
sharp onset): the FM parameters stay bit for bit, the loss of the first 2048 samples (windows
128/256/512) goes down, so does the attack region's spectral L2; the sound it optimises is
the synth's own; the outputs name it; bad options are refused.

Small for CI: one finetune (16 kHz, 80 Adam iterations of a 2048-sample window); the main fit
is not run (its Aδ compile takes a minute): the "fitted" result is a C5 voice with a too-slow
attack, as in Fig. 4.5."""

from __future__ import annotations

import json
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest
import soundfile
from scipy import signal

import dirax as dx
from dirax.audio import finetune as ft
from dirax.audio import matching
from dirax.audio.report import write_outputs
from dirax.audio.wav import load_target
from dirax.cli.main import main
from dirax.errors import AudioError
from tests.audio import toy

RATE = 16000
SOUNDS = Path(__file__).resolve().parents[2] / "examples" / "sounds"


@pytest.fixture(scope="module")
def sharp():
    """The bundled xylophone (a sharp onset), its first 0.25 s; the "fitted" start: a C5
    sine voice with one modulator and a 30 ms attack (too long, as in Fig. 4.5)."""
    target = load_target(SOUNDS / "xylophone_c5.wav", RATE).audio[: RATE // 4]
    synth = dx.audio.fm_synth(rate=RATE, duration=0.25)
    start = dx.audio.readout(synth.full_params())
    start["carrier_log2hz"] = np.log2(523.25)
    start["index"] = np.array([1.5, 0.0, 0.0, 0.0])
    start["adsr"] = np.array([0.03, 0.3, 0.2, 0.2])
    job = ft.Finetune(synth, start, target, onset=None)
    result = ft.run(job, iters=80)
    return {"synth": synth, "target": target, "start": start, "job": job, "result": result}


def test_fm_parameters_are_bit_identical(sharp):
    start, params = sharp["start"], sharp["result"].params
    assert set(params) == set(start)
    for name, value in start.items():
        if name != "adsr":
            assert np.array_equal(np.asarray(params[name]), np.asarray(value)), name
    assert not np.allclose(params["adsr"], start["adsr"])  # the ADSR did move


def test_loss_does_not_increase_and_the_attack_improves(sharp):
    result = sharp["result"]
    assert result.loss_before == pytest.approx(1.0, rel=1e-4)  # calibrated at the start
    assert result.loss_after <= result.loss_before
    assert result.loss_after < 0.8 * result.loss_before, result.summary()
    assert result.attack_l2_after < 0.8 * result.attack_l2_before, result.summary()
    assert 0 <= result.onset < 0.01  # the strike is at the start of the file
    assert np.isfinite(result.losses).all() and len(result.losses) == 80
    assert len(result.audio) == len(sharp["target"]) and np.isfinite(result.audio).all()


def test_the_optimised_sound_is_the_synth_and_the_written_sound(sharp):
    start, job = sharp["start"], sharp["job"]
    theta = job.start()  # silent impulse: the synth itself with the noise branch off
    rendered = sharp["synth"].render(samples=len(sharp["target"]), params=start)
    jax_sound = np.asarray(job.sound(jnp.asarray(theta, jnp.float32)))
    np.testing.assert_allclose(jax_sound, rendered[: ft.SAMPLES], atol=1e-5)
    np.testing.assert_allclose(job.full_sound(theta), rendered, atol=1e-5)
    # with an impulse: the JAX window is the head of the float64 full-length render
    moved = job.space.from_dict({"adsr": start["adsr"], "impulse_gain": 0.4})
    head = np.asarray(job.sound(jnp.asarray(moved, jnp.float32)))
    np.testing.assert_allclose(head, job.full_sound(moved)[: ft.SAMPLES], atol=1e-4)
    assert np.abs(head - jax_sound).max() > 0.1  # the impulse is in it


def test_cascade_equals_lfilter_in_series():
    values = {
        "impulse_lowshelf": np.array([8.0, 6.0, 0.5]),
        "impulse_highshelf": np.array([11.0, -5.0, -0.2]),
        "impulse_peak": np.array([10.0, 9.0, 2.0]),
        "impulse_lowpass": np.array(12.0),
        "impulse_highpass": np.array(6.0),
    }
    x = np.random.default_rng(0).normal(size=400)
    expected = x.copy()
    for b, a in ft.impulse_sos(values, RATE, np):
        expected = signal.lfilter(b, a, expected)
    sections = ft.impulse_sos({k: jnp.asarray(v) for k, v in values.items()}, RATE, jnp)
    out = np.asarray(ft.cascade_filter(jnp.asarray(x, jnp.float32), sections))
    np.testing.assert_allclose(out, expected, atol=2e-4 * np.abs(expected).max())


def test_outputs_name_the_finetune(sharp, tmp_path):
    """best_finetuned.wav and summary.json's "finetune" entry (a toy fit's result carries the
    finetune found above: the FM fit itself is too slow for CI)."""
    result = matching.fit(
        toy.square_tone,
        toy.target(2400),
        rate=RATE,
        restarts=1,
        iters=1,
        windows=(512,),
        progress=False,
    )
    result.finetuned = sharp["result"]
    files = write_outputs(tmp_path, result)
    assert soundfile.info(str(files["best_finetuned.wav"])).subtype == "PCM_16"
    summary = json.loads((tmp_path / "summary.json").read_text())
    entry = summary["finetune"]
    assert entry["loss_after"] == pytest.approx(sharp["result"].loss_after)
    assert entry["windows"] == [128, 256, 512] and entry["samples"] == 2048
    assert len(entry["adsr"]) == 4 and "impulse_gain" in entry["impulse"]


def test_bad_finetune_options(sharp):
    synth = sharp["synth"]
    with pytest.raises(AudioError, match="needs the FM synth"):
        ft.finetune_options(True, toy.square_tone)
    with pytest.raises(AudioError, match="unknown finetune options"):
        ft.finetune_options({"onsett": 0.1}, synth)
    with pytest.raises(AudioError, match="positive integer"):
        ft.finetune_options({"iters": 0}, synth)
    with pytest.raises(AudioError, match="outside the finetune's first 2048"):
        ft.Finetune(synth, sharp["start"], sharp["target"], onset=0.5)
    assert ft.finetune_options(False, toy.square_tone) is None


def test_cli_refuses_finetune_misuse(tmp_path, capsys):
    target = tmp_path / "target.wav"
    soundfile.write(str(target), toy.target(2400), toy.RATE, subtype="PCM_16")
    base = ["synth-fit", f"{Path(toy.__file__).resolve()}:square_tone", "--target", str(target)]
    assert main([*base, "--onset", "0.01", "--out", str(tmp_path / "a"), "--quiet"]) == 2
    assert "add --finetune" in capsys.readouterr().err
    assert main([*base, "--finetune", "--out", str(tmp_path / "b"), "--quiet"]) == 2
    assert "needs the FM synth" in capsys.readouterr().err
