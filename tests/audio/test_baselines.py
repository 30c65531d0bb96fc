"""The gradient-free baselines of sound matching (`dirax.audio.baselines`), the pitch verdict,
and the tanh-smoothed synth of the `tanh` baseline (`smooth_waveforms`).

Spec §6.1 item 17 (NSGA-II smoke test): pymoo population 20 x 30 generations on an in-domain
target; the best weighted loss decreases and a Pareto set comes back. On the step-dependent
toy of tests/audio/toy.py (its compile is seconds; the FM synth's is minutes)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import dirax as dx
from dirax.audio import baselines
from dirax.audio.losses import SpectralLoss
from dirax.audio.pitch import estimate_f0, pitch_verdict
from dirax.audio.synth import fm_synth
from dirax.errors import ParamError
from tests.audio import toy

WINDOWS = (512, 1024)


@pytest.fixture(scope="module")
def evaluator():
    target = toy.target(2400)
    loss = SpectralLoss.of(target, toy.RATE, WINDOWS)
    return baselines.ReadoutEvaluator(toy.square_tone, loss, len(target), 20)


def _starts(evaluator, count, seed):
    space = evaluator.space
    return evaluator.free_of(space.to_u(space.random_inits(count, np.random.default_rng(seed))))


def test_nsga2_smoke_population_20_for_30_generations(evaluator):
    population = _starts(evaluator, 20, seed=4)
    trace, front_x, front_f = baselines.nsga2_restart(
        evaluator, population, seconds=1e6, seed=1, generations=30
    )
    assert trace.evaluations == 20 * 30  # the initial population, then 29 offspring batches
    assert len(trace.losses) == 30 and trace.losses[-1] < trace.losses[0]
    assert np.all(np.diff(trace.losses) <= 0)  # best so far
    # the Pareto set: non-empty, mutually non-dominated, and its F is what the evaluator says
    assert len(front_x) >= 1 and front_f.shape == (len(front_x), 3)
    for i in range(len(front_f)):
        dominated = np.all(front_f <= front_f[i], axis=1) & np.any(front_f < front_f[i], axis=1)
        assert not dominated.any(), i
    again = evaluator.objectives(evaluator.terms(front_x))
    np.testing.assert_allclose(again, front_f, rtol=1e-5)
    # inside the declared ranges
    assert np.all(front_x >= evaluator.lo - 1e-9) and np.all(front_x <= evaluator.hi + 1e-9)


def test_cmaes_improves_on_its_start_and_stops_at_its_budget(evaluator):
    start = _starts(evaluator, 1, seed=5)[0]
    trace = baselines.cmaes_restart(evaluator, start, seconds=0.5, seed=2)
    first = evaluator.objectives(evaluator.terms(start[None]))[0].mean()
    assert trace.losses[0] == pytest.approx(first, rel=1e-6)  # row 0: the start itself
    assert trace.losses[-1] < trace.losses[0]
    assert trace.times[-2] < 0.5 + 1e-9  # no batch began after the budget was spent
    assert trace.evaluations == 1 + 20 * (len(trace.times) - 1)


def test_distance_is_the_l2_term_summed_over_windows():
    terms = np.arange(2 * 3 * 2, dtype=float).reshape(2, 3, 2)
    np.testing.assert_allclose(baselines.distance_of(terms), [0 + 1, 6 + 7])


def test_yin_pitch_and_octave_verdicts():
    rate = 16000
    t = np.arange(8000) / rate
    for f in (110.0, 330.0, 880.0):
        square = np.sign(np.sin(2 * np.pi * f * t)) * np.exp(-3 * t)
        assert abs(math.log2(estimate_f0(square, rate) / f)) < 0.01, f
    assert estimate_f0(np.zeros(4000), rate) is None
    assert pitch_verdict(441.0, 440.0) == "match"
    assert pitch_verdict(880.0, 440.0) == "octave +1"
    assert pitch_verdict(218.0, 440.0) == "octave -1"
    assert pitch_verdict(660.0, 440.0) == "off"
    assert pitch_verdict(None, 440.0) == "unknown"


# --- the tanh baseline's synth: smooth_waveforms = K ------------------------------------------


def _voice(waveform: str, sharpness: float):
    """A bare carrier (no modulation, gentle envelope) of `waveform`, NumPy reference."""
    synth = fm_synth(rate=16000, duration=0.25, smooth_waveforms=sharpness)
    params = dict(dx.audio.sample_params(synth, 3))
    params["index"] = np.zeros(4)
    params["carrier_mu"] = 10.0 * (np.arange(4) == dx.audio.WAVEFORMS.index(waveform))
    params["carrier_log2hz"] = np.array([math.log2(440.0)])
    out = synth.branches(2000, params=params, backend="numpy")[:, 0]
    return np.asarray(out, np.float64), params


@pytest.mark.parametrize("waveform", ["square", "saw"])
def test_smoothed_waveforms_are_finite_and_differ_only_near_jumps(waveform):
    k = 10.0
    sharp, params = _voice(waveform, 0.0)
    smooth, _ = _voice(waveform, k)
    assert np.all(np.isfinite(smooth))
    phase = 440.0 * (np.arange(2000) + 0.5) / 16000
    if waveform == "square":
        closeness = np.abs(np.sin(2 * np.pi * phase))  # the jumps: sin crosses 0
    else:
        closeness = np.sin(np.pi * np.mod(phase + 0.5, 1.0))  # the wrap at phase k + ½
    far = k * closeness > 5.0  # tanh(5) = 1 - 9e-5
    difference = np.abs(smooth - sharp)
    assert far.mean() > 0.5
    assert difference[far].max() < 1e-3
    assert difference[~far].max() > 0.05  # near the jumps they do differ


def test_smooth_waveforms_option_is_checked_and_default_unchanged():
    assert dx.audio.synth_options().smooth_waveforms == 0.0
    for bad in (-1.0, math.inf, "10", True):
        with pytest.raises(ParamError, match="smooth_waveforms"):
            dx.audio.synth_options(smooth_waveforms=bad)
