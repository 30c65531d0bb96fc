"""The §4.3.2 losses: STFT and mel filterbank against librosa, loss properties (spec §6.1
item 11), NaN-free gradients at silence, calibration, the deep-feature slot."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from dirax.audio import losses
from dirax.errors import AudioError

RATE = 16000


def tone(freq, seconds=0.3, rate=RATE, amp=0.5):
    t = np.arange(int(seconds * rate)) / rate
    return (amp * np.sin(2 * np.pi * freq * t)).astype(np.float32)


@pytest.mark.parametrize("n_fft", losses.WINDOWS)
def test_stft_matches_librosa(n_fft):
    librosa = pytest.importorskip("librosa")
    x = np.random.default_rng(0).normal(size=5000).astype(np.float32)
    ours = np.asarray(losses.stft(x, n_fft, losses.hop_of(n_fft)))
    ref = librosa.stft(x, n_fft=n_fft, hop_length=n_fft // 4, center=True, pad_mode="constant")
    assert ours.shape == ref.T.shape
    np.testing.assert_allclose(ours, ref.T, rtol=1e-4, atol=2e-3)


@pytest.mark.parametrize("n_fft", losses.WINDOWS)
def test_mel_filterbank_matches_librosa(n_fft):
    librosa = pytest.importorskip("librosa")
    n_mels = losses.mel_bands(n_fft)
    ref = librosa.filters.mel(sr=RATE, n_fft=n_fft, n_mels=n_mels)
    ours = losses.mel_filterbank(RATE, n_fft, n_mels)
    np.testing.assert_allclose(ours, ref, rtol=1e-4, atol=1e-7)
    assert np.all(ours.sum(axis=1) > 0), "no empty mel filter"


def test_hops_are_a_quarter_window():
    assert [losses.hop_of(w) for w in losses.WINDOWS] == [128, 256, 512]


@pytest.fixture(scope="module")
def loss():
    return losses.SpectralLoss.of(tone(440.0), RATE)


@pytest.fixture(scope="module")
def terms(loss):
    """loss.terms compiled once for every test of this module (one signal length)."""
    jitted = jax.jit(loss.terms)
    return lambda x: np.asarray(jitted(jnp.asarray(x, jnp.float32)))


def test_zero_for_identical_and_nonnegative(loss, terms):
    same = terms(loss.target)
    assert same.shape == (3, 3)
    other = terms(tone(660.0))
    assert np.all(other > 0)
    # zero up to float32 rounding (the target's spectra are computed in float64)
    assert np.all(np.abs(same) <= 1e-5 * other)


def test_symmetric():
    """L2, log-mel L2 and W1 are symmetric in (result, target)."""
    a, b = tone(440.0), tone(523.0, amp=0.3)
    mags = [np.asarray(losses.magnitude(losses.stft(x, 1024, normalized=True))) for x in (a, b)]
    bank = losses.mel_filterbank(RATE, 1024, 128)
    log_mel = [np.log(m @ bank.T + losses.LOG_EPS) for m in mags]
    cdf = [np.asarray(losses.frame_cdf(m)) for m in mags]
    for term in (
        lambda i, j: losses.spectral_l2(mags[i], mags[j]),
        lambda i, j: losses.log_mel_l2(mags[i], log_mel[j], bank),
        lambda i, j: losses.wasserstein_1d(mags[i], cdf[j]),
    ):
        ab, ba = float(term(0, 1)), float(term(1, 0))
        assert ab > 0
        np.testing.assert_allclose(ab, ba, rtol=1e-4)


def test_wasserstein_of_a_shifted_peak_is_the_shift():
    bins = 1025
    mag = np.full((1, bins), 0.0, np.float32)
    mag[0, 100] = 1.0
    for k in (1, 7, 40, 300):
        shifted = np.roll(mag, k, axis=1)
        w = float(losses.wasserstein_1d(jnp.asarray(shifted), losses.frame_cdf(mag)))
        expected = k / (bins - 1)
        assert abs(w - expected) <= 1.0 / (bins - 1), (k, w, expected)


def test_nan_free_at_silence(loss):
    """Value and gradient finite for a silent result, against a tone and against silence."""
    silent_target = losses.SpectralLoss.of(np.zeros_like(loss.target), RATE, windows=(512,))
    for target in (loss, silent_target):
        value_and_grad = jax.jit(jax.value_and_grad(lambda x, t=target: t.total(t.terms(x))))
        value, grad = value_and_grad(jnp.zeros_like(jnp.asarray(loss.target)))
        assert np.isfinite(float(value)) and np.all(np.isfinite(np.asarray(grad)))
    assert float(value) == pytest.approx(0.0, abs=1e-6)  # silence against silence


def test_calibration_makes_terms_equal_at_the_median_init(loss, terms):
    rng = np.random.default_rng(1)
    batch = [
        tone(f, amp=a)
        for f, a in zip(rng.uniform(100, 2000, 9), rng.uniform(0.1, 1, 9), strict=True)
    ]
    table = np.stack([terms(x) for x in batch])
    calibrated = loss.calibrate(table)
    weighted = np.median(table.sum(axis=-1) * calibrated.weights, axis=0)
    np.testing.assert_allclose(weighted, 1.0, rtol=1e-5)
    assert weighted.max() <= 2 * weighted.min()
    # before calibration the raw terms are orders of magnitude apart
    raw = np.median(table.sum(axis=-1), axis=0)
    assert raw.max() > 10 * raw.min()


def test_too_short_target_is_refused():
    with pytest.raises(AudioError, match="largest STFT window"):
        losses.SpectralLoss.of(np.ones(1000, np.float32), RATE)


def test_frequency_domain_filter_slot(loss, terms):
    """A response of 1 everywhere is no filter; 0 for the second branch removes it."""
    x = jnp.asarray(loss.target)
    branches = jnp.stack([x, jnp.asarray(tone(1000.0))])
    keep_first = lambda n: jnp.stack(  # noqa: E731
        [jnp.ones(n // 2 + 1, jnp.complex64), jnp.zeros(n // 2 + 1, jnp.complex64)]
    )
    filtered = np.asarray(jax.jit(lambda b: loss.terms(b, keep_first))(branches))
    assert np.all(np.abs(filtered) <= 1e-5 * terms(tone(1000.0)))


def test_deep_feature_slot_is_off_by_default_and_pluggable(loss):
    assert loss.deep is None
    with pytest.raises(AudioError, match="cannot|no internet"):
        losses.wav2clip_loss()
    projection = jnp.asarray(np.random.default_rng(0).normal(size=(2048, 8)), jnp.float32)

    def embed(frames):  # a random-projection "network" standing in for wav2clip
        return jnp.tanh(frames @ projection[: frames.shape[-1]])

    deep = losses.DeepFeatureLoss(embed, weight=0.5, windows=(256, 512))
    with_deep = losses.SpectralLoss.of(loss.target, RATE, windows=(512,), deep=deep)
    x = jnp.asarray(tone(600.0))
    key = jax.random.PRNGKey(0)
    plain = float(with_deep.total(jax.jit(with_deep.terms)(x)))
    value_and_grad = jax.jit(
        jax.value_and_grad(lambda a: with_deep.total(with_deep.terms(a), a, key))
    )
    total, grad = value_and_grad(x)
    assert float(total) > plain and np.all(np.isfinite(np.asarray(grad)))
    same = float(jax.jit(deep)(jnp.asarray(loss.target), jnp.asarray(loss.target), key))
    assert same == 0.0
