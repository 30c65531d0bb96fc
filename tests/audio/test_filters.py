"""The synth's filters against scipy.signal (spec §6.1 test 9; test 10's frequency-domain proxy)."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy import signal

from dirax.audio import filters, fm_synth, sample_params

RATE = 16000.0
N_FFT = 1024


def worn():
    return filters.bins(N_FFT, np)


@pytest.mark.parametrize("kind", ["lowpass", "highpass"])
@pytest.mark.parametrize("order", [1, 2, 4])
@pytest.mark.parametrize("cutoff", [80.0, 1000.0, 7000.0])
def test_butterworth_response_equals_scipy(kind, order, cutoff):
    ours = filters.butterworth_response(kind, cutoff, order, RATE, N_FFT, np)
    sos = signal.butter(order, cutoff, btype=kind, fs=RATE, output="sos")
    _, theirs = signal.sosfreqz(sos, worN=worn())
    np.testing.assert_allclose(ours, theirs, atol=1e-6)


def test_rbj_lowpass_at_q_one_over_root_two_is_butterworth_two():
    b, a = filters.rbj_biquad("lowpass", 1500.0, 0.0, 1 / math.sqrt(2), RATE, np)
    _, rbj = signal.freqz(b, a, worN=worn())
    _, butter = signal.sosfreqz(signal.butter(2, 1500.0, fs=RATE, output="sos"), worN=worn())
    np.testing.assert_allclose(rbj, butter, atol=1e-6)
    b, a = filters.rbj_biquad("highpass", 300.0, 0.0, 1 / math.sqrt(2), RATE, np)
    _, rbj = signal.freqz(b, a, worN=worn())
    hp = signal.butter(2, 300.0, btype="highpass", fs=RATE, output="sos")
    np.testing.assert_allclose(rbj, signal.sosfreqz(hp, worN=worn())[1], atol=1e-6)


@pytest.mark.parametrize("kind", ["lowshelf", "highshelf", "peak"])
def test_eq_responses_equal_freqz_and_reach_their_gain(kind):
    f0, gain, q = 900.0, 7.5, 0.9
    b, a = filters.rbj_biquad(kind, f0, gain, q, RATE, np)
    ours = filters.biquad_response(b, a, N_FFT, np)
    np.testing.assert_allclose(ours, signal.freqz(b, a, worN=worn())[1], atol=1e-9)
    db = lambda w: 20 * np.log10(np.abs(signal.freqz(b, a, worN=[w])[1][0]))  # noqa: E731
    edge = {"lowshelf": (0.0, math.pi), "highshelf": (math.pi, 0.0), "peak": (None, 0.0)}[kind]
    if kind == "peak":
        assert db(2 * math.pi * f0 / RATE) == pytest.approx(gain, abs=1e-6)
    else:
        assert db(edge[0]) == pytest.approx(gain, abs=1e-6)
    assert db(edge[1]) == pytest.approx(0.0, abs=1e-6 if kind != "peak" else 1e-3)


def test_chain_response_jax_matches_the_time_domain_chain():
    """branch_responses (JAX, float32) equals sosfreqz of the SOS chain filter_signal runs."""
    synth = fm_synth(noise=True, noise_adsr="own", rate=RATE, butterworth_order=4)
    values = synth.full_params(sample_params(synth, 5))
    respond = jax.jit(lambda v: filters.branch_responses(v, synth.options, RATE, N_FFT))
    h = np.asarray(respond(values))
    for row, chain in enumerate(filters.CHAINS):
        sos = filters.chain_sos(values, chain, 4, RATE)
        _, reference = signal.sosfreqz(sos, worN=worn())
        np.testing.assert_allclose(h[row], reference, rtol=2e-3, atol=2e-4)


def test_filter_params_get_gradients_through_the_response():
    synth = fm_synth(rate=RATE)
    values = {k: jnp.asarray(v, jnp.float32) for k, v in synth.full_params().items()}

    def energy(v):
        return jnp.sum(jnp.abs(filters.branch_responses(v, synth.options, RATE, 256)[0]) ** 2)

    g = jax.jit(jax.grad(energy))(values)
    assert float(g["fm_lowpass"]) > 0  # a higher cut-off passes more
    assert float(g["fm_highpass"]) < 0
    assert np.all(np.isfinite(np.asarray(g["fm_peak"])))


def test_time_domain_biquad_matches_lfilter_and_finite_differences():
    rng = np.random.default_rng(0)
    x = rng.normal(size=256)
    with jax.enable_x64(True):
        b, a = filters.rbj_biquad("peak", 1200.0, 6.0, 2.0, RATE, jnp)
        y = filters.biquad_filter(jnp.asarray(x), b, a)
        np.testing.assert_allclose(
            np.asarray(y), signal.lfilter(np.asarray(b), np.asarray(a), x), rtol=1e-10, atol=1e-12
        )
        weights = jnp.asarray(rng.normal(size=256))

        def loss(theta):  # theta = (f0, gain dB, Q)
            bb, aa = filters.rbj_biquad("peak", theta[0], theta[1], theta[2], RATE, jnp)
            return jnp.sum(weights * filters.biquad_filter(jnp.asarray(x), bb, aa))

        theta = jnp.asarray([1200.0, 6.0, 2.0])
        loss = jax.jit(loss)
        grad = np.asarray(jax.jit(jax.grad(loss))(theta))
        steps = np.array([1e-3, 1e-6, 1e-6]) * np.asarray(theta)
        fd = [
            (float(loss(theta.at[i].add(h))) - float(loss(theta.at[i].add(-h)))) / (2 * h)
            for i, h in enumerate(steps)
        ]
    np.testing.assert_allclose(grad, fd, rtol=1e-4)


def proxy_error(x, values, n_fft):
    """|| |H·STFT(x)| - |STFT(sosfilt(x))| ||_F / || |STFT(sosfilt(x))| ||_F, 2 edge frames out."""
    sos = filters.chain_sos(values, "fm", 2, RATE)
    h = filters.chain_response(values, "fm", 2, RATE, n_fft, np)
    hop = dict(nperseg=n_fft, noverlap=3 * n_fft // 4, boundary=None)
    plain = signal.stft(x, **hop)[2]
    true = np.abs(signal.stft(signal.sosfilt(sos, x), **hop)[2])[:, 2:-2]
    proxy = np.abs(h[:, None] * plain)[:, 2:-2]
    return np.linalg.norm(proxy - true) / np.linalg.norm(true)


def test_frequency_domain_proxy_on_a_stationary_input():
    """|H·STFT(x)| matches |STFT(sosfilt(x))| for a steady tone plus noise through an in-domain
    chain (the approximation §4.3.1.4 relies on). An impulse through a resonant peak (Q 10,
    +24 dB) at the finetune's 128 window breaks it: why the finetune filters in time."""
    rng = np.random.default_rng(1)
    n = np.arange(16384)
    steady = np.sin(2 * np.pi * 440 * n / RATE) + 0.3 * rng.normal(size=n.size)
    synth = fm_synth(rate=RATE)
    gentle = synth.full_params(sample_params(synth, 2))
    assert proxy_error(steady, gentle, N_FFT) < 0.05
    resonant = dict(gentle, fm_peak=np.array([math.log2(1000.0), 24.0, math.log2(10.0)]))
    impulse = np.zeros(n.size)
    impulse[1000] = 1.0
    assert proxy_error(impulse, resonant, 128) > 0.5
    assert proxy_error(impulse, resonant, 128) > 2 * proxy_error(steady, resonant, 128)
