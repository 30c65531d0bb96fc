"""The FM synth of Figure 4.1 as a dirax program over t (spec §1): layout, waveforms, envelope,
options, rendering on NumPy and JAX, in-domain parameters."""

from __future__ import annotations

import math

import numpy as np
import pytest

import dirax as dx
from dirax.audio import SynthOptions, fm_synth, random_start, readout, sample_params, waveforms
from dirax.audio.synth import WAVEFORM_FUNCTIONS, adsr

RATE = 16000
N = 2048


@pytest.fixture(scope="module")
def synth():
    return fm_synth(rate=RATE)


@pytest.fixture(scope="module")
def target(synth):
    return sample_params(synth, 7)


def test_synth_is_a_program_over_t_in_seconds(synth):
    assert isinstance(synth, dx.Program)
    assert synth.axes == ("t",)
    assert 40 <= synth.param_count["without_sigma"] <= 70
    full = fm_synth(exp_release=True, am=True, noise=True, noise_adsr="own")
    assert 40 <= full.param_count["without_sigma"] <= 70
    assert full.param_count["with_sigma"] == full.param_count["without_sigma"] + 20


def test_render_is_filtered_float32_and_numpy_agrees_with_jax(synth, target):
    y = synth.render(samples=N, rate=RATE, params=target)
    assert y.shape == (N,) and y.dtype == np.float32 and np.all(np.isfinite(y))
    assert 0.01 < np.abs(y).max() < 10
    on_jax = synth.branches(N, params=target)
    on_numpy = synth.branches(N, params=target, backend="numpy", dtype=np.float64)
    assert on_jax.shape == (N, 2)
    np.testing.assert_allclose(on_jax, on_numpy, atol=2e-3)  # float32 phase at ~1000 cycles
    assert np.all(on_numpy[:, 1] == 0)  # no noise module, no noise


def test_sample_i_sits_at_its_centre_in_seconds():
    @dx.program(params={}, axes=("t",))
    def clock(t, p):
        return t

    timed = fm_synth(rate=RATE)  # borrow the rate pass of an AudioProgram
    program = dx.Program(clock.fn, {}, ("t",), "clock", passes=timed.passes)
    t = program.render(shape=(4,), backend="numpy", dtype=np.float64)
    np.testing.assert_allclose(t, (np.arange(4) + 0.5) / RATE)


def test_jax_function_runs_the_synth(synth, target):
    f = dx.jax_function(synth, shape=(256,), method="ad")
    out = np.asarray(f({k: np.asarray(v, np.float32) for k, v in target.items()}))
    np.testing.assert_allclose(out, synth.branches(256, params=target), atol=1e-5)


PHASE = (np.arange(4096) + 0.5) / 4096 * 8  # 8 whole periods


@pytest.mark.parametrize(
    ("name", "fundamental"),
    [("sin", 1.0), ("square", 4 / math.pi), ("triangle", 8 / math.pi**2), ("saw", 2 / math.pi)],
)
def test_waveforms_are_phase_aligned(name, fundamental):
    """Every waveform has a positive sin(2π phi) component (spec §1.4), of the textbook size."""

    @dx.program(params={}, axes=("t",), name=f"wave_{name}")
    def wave(t, p):
        return WAVEFORM_FUNCTIONS[name](t * (8 / 4096))

    w = wave.render(shape=(4096,), backend="numpy", dtype=np.float64)
    assert 2 * np.mean(w * np.sin(2 * np.pi * PHASE)) == pytest.approx(fundamental, rel=1e-3)
    assert abs(np.mean(w * np.cos(2 * np.pi * PHASE))) < 1e-3
    # extremes within one sample step of the ramps (2 per period of 512 samples)
    assert w.min() == pytest.approx(-1, abs=5e-3) and w.max() == pytest.approx(1, abs=5e-3)


def reference_adsr(t, a, d, s, r, off, exp_release=False):
    held = np.minimum(t, off)
    level = np.where(held < a, held / a, np.maximum(1 - (1 - s) * (held - a) / d, s))
    e = np.maximum(t - off, 0)
    tail = np.exp(-e / r) if exp_release else np.maximum(1 - e / r, 0)
    return level * tail


@pytest.mark.parametrize("exp_release", [False, True])
def test_adsr_stages(exp_release):
    stages = (0.05, 0.1, 0.6, 0.2)

    @dx.program(
        params={"adsr": dx.param(stages), "off": dx.param(0.3)},
        axes=("t",),
        name=f"env_{exp_release}",
    )
    def env(t, p):
        return adsr(t * 1e-3, p.adsr, p.off, exp_release=exp_release)

    t = (np.arange(700) + 0.5) * 1e-3
    ours = env.render(shape=(700,), backend="numpy", dtype=np.float64)
    np.testing.assert_allclose(ours, reference_adsr(t, *stages, 0.3, exp_release), atol=1e-12)


def test_options_change_the_program():
    base = fm_synth(rate=RATE)
    noisy = fm_synth(noise=True, noise_adsr="own", am=True, rate=RATE)
    assert {"noise_gain", "noise_adsr", "noise_note_off", "am"} <= {p.name for p in noisy.params}
    assert not {"noise_gain", "am"} & {p.name for p in base.params}
    params = sample_params(noisy, 3)
    out = noisy.branches(N, params=params)
    assert np.std(out[:, 1]) > 1e-3  # the noise branch sounds
    again = noisy.branches(N, params=params, seed=1)
    np.testing.assert_array_equal(out[:, 0], again[:, 0])
    assert not np.array_equal(out[:, 1], again[:, 1])  # one noise draw per seed
    assert isinstance(noisy.options, SynthOptions) and noisy.options.am


def test_in_domain_parameters(synth):
    target = sample_params(synth, 11)
    start = random_start(synth, 11)
    assert set(target) == set(start) == {p.name for p in synth.params}
    for spec in synth.params:
        init = synth.declarations[spec.name].init
        if init is not None:
            lo, hi = (np.broadcast_to(b, (spec.size,)) for b in init)
            assert np.all((lo <= start[spec.name]) & (start[spec.name] <= hi)), spec.name
    assert set(waveforms(target).values()) <= {"sin", "square", "triangle", "saw"}
    assert all(np.all(np.asarray(v) == 0) for k, v in readout(start).items() if "sigma" in k)
    assert sample_params(synth, 11)["carrier_log2hz"] == pytest.approx(target["carrier_log2hz"])


def test_adelta_gradient_of_the_full_synth_on_numpy(synth):
    """One Aδ vjp of the whole synth at a random start: finite, reaching the scores and the
    carrier pitch, where AD gives the scores nothing."""
    params = random_start(synth, 2)
    cot = np.random.default_rng(0).normal(size=(N, 2))
    g = synth.vjp(params, cot, method="adelta", backend="numpy")
    assert all(np.all(np.isfinite(v)) for v in g.values())
    assert np.any(g["carrier_mu"] != 0) and np.any(g["mod1_sigma"] != 0)
    ad = synth.vjp(params, cot, method="ad", backend="numpy")
    assert np.all(ad["carrier_mu"] == 0) and np.all(ad["mod1_sigma"] == 0)
