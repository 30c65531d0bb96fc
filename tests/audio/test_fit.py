"""The sound-matching procedure on an in-domain, step-dependent target (spec §6.1 items 13
and 15, reduced): the loss decreases, Aδ recovers the pitch, AD cannot move it, Aδ succeeds
in more restarts than AD with the same starts; outputs, checkpoints and history.

Kept small for CI: 0.25 s at 16 kHz, windows 512/1024 (the 2048 window is tested in
test_losses), 6 restarts x 100 iterations."""

from __future__ import annotations

import json

import numpy as np
import pytest
import soundfile

import dirax as dx
from dirax.audio import matching as audio_fit
from dirax.audio import procedure
from dirax.audio.losses import SpectralLoss
from dirax.audio.options import synth_options
from dirax.audio.registry import declarations
from dirax.audio.synth import adsr
from dirax.optimize.space import ParamSpace
from tests.audio import toy

SETTINGS = dict(rate=toy.RATE, restarts=6, iters=100, seed=3, windows=(512, 1024))


@pytest.fixture(scope="module")
def target():
    return toy.target()


@pytest.fixture(scope="module")
def runs(target, tmp_path_factory):
    out = tmp_path_factory.mktemp("fit")
    adelta = audio_fit.fit(
        toy.square_tone, target, method="adelta", out=out, progress=False, **SETTINGS
    )
    ad = audio_fit.fit(toy.square_tone, target, method="ad", progress=False, **SETTINGS)
    return {"adelta": adelta, "ad": ad, "out": out}


def test_loss_decreases_and_stays_finite(runs):
    for method in ("adelta", "ad"):
        losses = runs[method].losses
        assert np.isfinite(losses[0]).all()
        first = np.median(losses[0])
        last = np.nanmin(losses, axis=0)  # each restart's best
        if method == "adelta":
            assert np.median(last) <= 0.3 * first, (np.median(last), first)
        else:  # AD still moves the continuous parameters: every restart improves on its start
            assert (last < losses[0]).all(), (last, losses[0])


def test_adelta_recovers_the_pitch_ad_cannot_move_it(runs):
    best = runs["adelta"].params
    assert abs(best["f"] - toy.TRUE["f"]) / toy.TRUE["f"] < 0.01, best
    assert abs(best["decay"] - toy.TRUE["decay"]) / toy.TRUE["decay"] < 0.2, best
    # AD: the pitch acts only through jumps, so every restart's f stays where it started
    ad = runs["ad"]
    space = ParamSpace.of(toy.square_tone)
    rng = np.random.default_rng(SETTINGS["seed"])
    starts = space.random_inits(SETTINGS["restarts"], rng)[:, space.names.index("f")]
    recorded = [p["f"] for p in ad.selected_params]
    assert all(np.min(np.abs(starts - f)) < 1e-3 * f for f in recorded), (recorded, starts)


def test_adelta_succeeds_in_more_restarts_than_ad(runs):
    errors = {m: runs[m].restart_terms[:, 0, -1] for m in ("adelta", "ad")}  # L2 at 1024
    floor = min(float(np.nanmin(e)) for e in errors.values())
    success = {m: int(np.sum(e < 2 * floor)) for m, e in errors.items()}
    assert success["adelta"] > success["ad"], success


def test_outputs(runs, target):
    out = runs["out"]
    result = runs["adelta"]
    for name in (
        "best.wav",
        "params.json",
        "spectrograms.png",
        "convergence.png",
        "history.csv",
        "summary.json",
    ):
        assert (out / name).is_file(), name
    info = soundfile.info(str(out / "best.wav"))
    assert info.subtype == "PCM_16" and info.samplerate == toy.RATE
    assert info.frames == len(target)
    assert len(result.selected) == len(result.selected_audio) >= 1
    for k in range(1, len(result.selected)):
        assert (out / f"best_{k + 1}.wav").is_file()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["best_restart"] == result.selected[0]
    assert set(summary["weights"]) == {"l2", "logmel", "wasserstein"}
    params = json.loads((out / "params.json").read_text())
    assert params["rate"] == toy.RATE and params["samples"] == len(target)
    assert params["params"]["f"] == pytest.approx(result.params["f"])
    rows = (out / "history.csv").read_text().splitlines()
    assert rows[0].startswith("iteration,restart,time_s,loss,l2_512,l2_1024,logmel_512")
    assert len(rows) > 1 + SETTINGS["iters"]  # several restarts per iteration


def test_terminated_restarts_are_not_selected(runs):
    result = runs["adelta"]
    for r in result.selected:
        assert result.status[r] != "terminated"


def test_checkpoint_round_trip_and_mismatch(tmp_path):
    r, n = 3, 2
    state = procedure.LoopState(
        u=np.ones((r, n), np.float32),
        init_u=np.zeros((r, n), np.float32),
        opt_leaves=[np.zeros(r, np.int32), np.ones((r, n), np.float32)],
        best_u=np.ones((r, n), np.float32),
        best_loss=np.array([1.0, 2.0, np.inf]),
        status=np.array([0, 1, 2], np.int8),
        stopped_at=np.array([-1, 10, 4]),
        clock=np.array([1.0, 2.0, 3.0]),
        weights=np.array([1.0, 2.0, 3.0], np.float32),
        iteration=7,
        wall=1.5,
    )
    state.history = {
        "iteration": [0, 1],
        "time": [np.zeros(r)] * 2,
        "loss": [np.ones(r)] * 2,
        "terms": [np.ones((r, 3, 2))] * 2,
    }
    fingerprint = {"synth": "toy", "seed": 1}
    procedure.save_checkpoint(tmp_path, state, fingerprint)
    back = procedure.load_checkpoint(tmp_path, fingerprint)
    assert back.iteration == 7 and back.wall == 1.5
    np.testing.assert_array_equal(back.status, state.status)
    np.testing.assert_array_equal(back.weights, state.weights)
    assert len(back.history["terms"]) == 2
    with pytest.raises(procedure.AudioError, match="different fit .*seed"):
        procedure.load_checkpoint(tmp_path, {"synth": "toy", "seed": 2})


# --- spec §6.1 item 16: dead-gradient recovery (Eq. 4.3a against the plain clamp) ------------

ENVELOPE = declarations(synth_options(), toy.RATE, 0.25)


@dx.program(params={"adsr": ENVELOPE["adsr"]}, axes=("t",))
def enveloped_tone(t, p):
    """The FM synth's own ADSR (`audio.synth.adsr`, its declared bounds) on a 440 Hz sine."""
    seconds = t / toy.RATE
    return 0.5 * adsr(seconds, p.adsr, 0.2) * dx.sin(2 * np.pi * 440.0 * seconds)


def _attack_after(method: str, target, start: np.ndarray) -> float:
    """The attack a 60-iteration fit ends at from `start` (no clipping of the start),
    gradients of this continuous program by AD either way: only the clamp differs."""
    config = procedure.AudioFitConfig(
        samples=len(target),
        rate=toy.RATE,
        iters=60,
        restarts=1,
        method=method,
        early_termination=False,
        windows=(512, 1024),
    ).validate()
    model = procedure.SynthModel(enveloped_tone, config.samples, method)
    objective = procedure.Objective(model, SpectralLoss.of(target, toy.RATE, (512, 1024)), config)
    state = procedure.initial_state(objective, start[None])
    objective.loss = objective.loss.with_weights(state.weights)
    state = procedure.run_loop(objective, state, procedure.LoopHooks())
    theta = objective.space.to_theta(state.best_u[0])
    return float(theta[0])


def test_dead_gradient_recovery():
    true = np.array([0.05, 0.05, 0.5, 0.1])
    target = np.asarray(enveloped_tone.render(shape=(4000,), params={"adsr": true}), np.float32)
    start = true.copy()
    start[0] = -0.1  # clamped to the shortest stage: plain AD sees no attack at all
    recovered = _attack_after("adelta", target, start)
    assert abs(recovered - 0.05) < 0.2 * 0.05, recovered
    assert _attack_after("ad", target, start) == pytest.approx(-0.1)  # the plain clamp: stuck
