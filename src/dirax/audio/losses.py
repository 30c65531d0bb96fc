"""Sound-matching losses (dissertation §4.3.2), in JAX: spectral L2, log-mel L2, Wasserstein.

Between a synth's rendered (or frequency-domain filtered) signal and the optimizer: every term
is computed at three STFT resolutions (windows 512, 1024, 2048, 75 % overlap: hops 128, 256,
512) against a target whose spectra are computed once. `SpectralLoss.terms` returns a
(3 terms, 3 windows) table; the weighted total `calibrated` makes the terms contribute equally
(λ_i = 1 / median over the restarts' initial values of term i summed over windows).

Every term is NaN-free at silence: magnitudes are sqrt(|X|² + ε²) (finite slope at 0), log-mel
adds ε before the log, and the Wasserstein term normalises each frame's spectrum with a small
floor (a silent frame is the uniform distribution, so two silent frames are at distance 0).
A pluggable deep-feature loss slot (`DeepFeatureLoss`) exists, off by default: the chapter's
wav2clip weights are downloaded at run time from GitHub, which cannot happen here.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import jax
import jax.numpy as jnp
import numpy as np

from dirax.errors import AudioError

WINDOWS = (512, 1024, 2048)
OVERLAP = 0.75  # hop = window / 4
TERMS = ("l2", "logmel", "wasserstein")
MAG_EPS = 1e-6  # |X| = sqrt(|X|^2 + MAG_EPS^2): d|X| finite at X = 0 (normalised units)
LOG_EPS = 1e-5  # log(mel + LOG_EPS)
W_FLOOR = 1e-6  # per-bin floor before normalising a frame to a distribution


def mel_bands(n_fft: int) -> int:
    """Mel bands per window: 64 at 512 (more would leave empty filters), 128 above."""
    return 64 if n_fft <= 512 else 128


def hop_of(n_fft: int) -> int:
    return int(round(n_fft * (1 - OVERLAP)))


def hann(n_fft: int) -> np.ndarray:
    """The periodic Hann window (scipy's `get_window('hann', n, fftbins=True)`)."""
    n = np.arange(n_fft)
    return (0.5 - 0.5 * np.cos(2 * np.pi * n / n_fft)).astype(np.float32)


def stft(x, n_fft: int, hop: int | None = None, *, normalized: bool = False, xp=jnp):
    """Complex STFT (frames, n_fft // 2 + 1) of a 1-D signal (the last axis), centred.

    The signal is zero-padded by n_fft // 2 on both sides (librosa's `center=True,
    pad_mode="constant"`), framed every `hop` samples, Hann-windowed and rfft'ed; frame j is
    centred on sample j * hop. `normalized` divides by the window's sum, so a full-scale sine
    peaks near 0.5 at every window size (the terms of different windows are comparable).
    """
    hop = hop or hop_of(n_fft)
    x = xp.asarray(x)
    pad = n_fft // 2
    padded = xp.pad(x, [(0, 0)] * (x.ndim - 1) + [(pad, pad)])
    window = hann(n_fft)
    frames = _frames_of(padded, n_fft, hop, xp) * window
    spectrum = xp.fft.rfft(frames, axis=-1)
    return spectrum / float(window.sum()) if normalized else spectrum


def _frames_of(x, n_fft: int, hop: int, xp):
    """(..., frames, n_fft) frames every `hop` samples. When hop divides n_fft the frames are
    n_fft / hop consecutive blocks of a reshape, laid side by side (slices and a concat: far
    cheaper for XLA to compile and differentiate than a gather); otherwise a gather."""
    n_frames = 1 + (x.shape[-1] - n_fft) // hop
    if n_fft % hop:
        index = np.arange(n_frames)[:, None] * hop + np.arange(n_fft)[None, :]
        return x[..., index]
    per = n_fft // hop
    blocks = x[..., : (n_frames + per - 1) * hop]
    blocks = blocks.reshape(*x.shape[:-1], n_frames + per - 1, hop)
    return xp.concatenate([blocks[..., k : k + n_frames, :] for k in range(per)], axis=-1)


def hz_to_mel(f):
    """Slaney's mel scale (librosa's default, htk=False): linear below 1 kHz, log above."""
    f = np.asarray(f, dtype=np.float64)
    f_sp, min_log_hz = 200.0 / 3, 1000.0
    min_log_mel, logstep = min_log_hz / f_sp, math.log(6.4) / 27.0
    return np.where(
        f >= min_log_hz,
        min_log_mel + np.log(np.maximum(f, 1e-10) / min_log_hz) / logstep,
        f / f_sp,
    )


def mel_to_hz(m):
    m = np.asarray(m, dtype=np.float64)
    f_sp, min_log_hz = 200.0 / 3, 1000.0
    min_log_mel, logstep = min_log_hz / f_sp, math.log(6.4) / 27.0
    return np.where(m >= min_log_mel, min_log_hz * np.exp(logstep * (m - min_log_mel)), f_sp * m)


def mel_filterbank(rate: int, n_fft: int, n_mels: int) -> np.ndarray:
    """(n_mels, n_fft // 2 + 1) triangular filters, Slaney-normalised (area 1 per band), 0 Hz
    to Nyquist: the definition of `librosa.filters.mel` with its defaults."""
    freqs = np.linspace(0, rate / 2, n_fft // 2 + 1)
    edges = mel_to_hz(np.linspace(hz_to_mel(0.0), hz_to_mel(rate / 2), n_mels + 2))
    widths = np.diff(edges)
    ramps = edges[:, None] - freqs[None, :]
    lower = -ramps[:-2] / widths[:-1, None]
    upper = ramps[2:] / widths[1:, None]
    weights = np.maximum(0, np.minimum(lower, upper))
    weights *= (2.0 / (edges[2:] - edges[:-2]))[:, None]  # Slaney: equal area
    return weights.astype(np.float32)


def magnitude(spectrum, xp=jnp):
    """sqrt(|X|^2 + eps^2): |X| away from 0, with a finite derivative at silence."""
    return xp.sqrt(xp.real(spectrum) ** 2 + xp.imag(spectrum) ** 2 + MAG_EPS**2)


def spectral_l2(mag, target_mag):
    """mean over bins x frames of (|S| - |T|)^2."""
    return jnp.mean((mag - target_mag) ** 2)


def log_mel_l2(mag, target_log_mel, bank):
    """mean of (log(M |S| + eps) - log(M |T| + eps))^2 over mel bands x frames."""
    return jnp.mean((jnp.log(mag @ bank.T + LOG_EPS) - target_log_mel) ** 2)


def frame_cdf(mag, xp=jnp):
    """Each frame's spectrum as a distribution over frequency (with a floor), its CDF."""
    p = mag + W_FLOOR
    return xp.cumsum(p / xp.sum(p, axis=-1, keepdims=True), axis=-1)


def wasserstein_1d(mag, target_cdf):
    """W1 along frequency per frame, averaged over frames; frequency in [0, 1] (0 Hz to
    Nyquist), so a peak moved by k bins is at distance k / (bins - 1):
    W1(p, q) = sum_k |CDF_p(k) - CDF_q(k)| * df."""
    df = 1.0 / (mag.shape[-1] - 1)
    return jnp.mean(jnp.sum(jnp.abs(frame_cdf(mag) - target_cdf), axis=-1)) * df


@dataclass(frozen=True)
class TargetSpectra:
    """One window's precomputed target quantities."""

    n_fft: int
    hop: int
    mag: np.ndarray
    log_mel: np.ndarray
    cdf: np.ndarray
    bank: np.ndarray


def target_spectra(target: np.ndarray, rate: int, n_fft: int) -> TargetSpectra:
    hop = hop_of(n_fft)
    bank = mel_filterbank(rate, n_fft, mel_bands(n_fft))
    spectrum = stft(np.asarray(target, np.float64), n_fft, hop, normalized=True, xp=np)
    mag = magnitude(spectrum, xp=np)
    return TargetSpectra(
        n_fft=n_fft,
        hop=hop,
        mag=mag.astype(np.float32),
        log_mel=np.log(mag @ bank.T + LOG_EPS).astype(np.float32),
        cdf=frame_cdf(mag, xp=np).astype(np.float32),
        bank=bank,
    )


# branches (B, N) and a window -> the mixed complex STFT; see `mixed_spectrum`
Responses = Callable[[int], jnp.ndarray]  # n_fft -> (B, n_fft // 2 + 1) complex responses


def mixed_spectrum(branches, n_fft: int, responses: Responses | None = None):
    """STFT of the mix of `branches` ((N,) or (B, N)): with `responses`, each branch's STFT is
    multiplied by its filter's frequency response on this window's bin grid before the sum
    (the frequency-domain IIR of §4.3.1.4; the STFT is linear, so complex values add)."""
    spectra = stft(branches, n_fft, normalized=True)
    if responses is None:
        return spectra if spectra.ndim == 2 else jnp.sum(spectra, axis=0)
    return jnp.sum(spectra * responses(n_fft)[:, None, :], axis=0)


@dataclass(frozen=True)
class DeepFeatureLoss:
    """The pluggable deep-feature term (wav2clip in the dissertation), off by default.

    `embed` maps frames (F, window) to embeddings (F, D) in JAX; each call picks one window
    of `windows` at random (the chapter's per-iteration stochastic choice), frames both
    signals with hop window / 4 by index gathering (differentiable, unlike librosa's framing)
    and returns the mean squared embedding distance. The wav2clip checkpoint cannot be used
    here (see `wav2clip_loss`); any JAX embedding, a random projection included, plugs in.
    """

    embed: Callable
    weight: float = 1.0
    windows: tuple[int, ...] = WINDOWS

    def __call__(self, audio, target, key):
        def one(window):
            def distance(_):
                frames_of = _frames(window)
                return jnp.mean((self.embed(frames_of(audio)) - self.embed(frames_of(target))) ** 2)

            return distance

        choice = jax.random.randint(key, (), 0, len(self.windows))
        return jax.lax.switch(choice, [one(w) for w in self.windows], None)


def _frames(window: int):
    def frame(x):
        n_frames = 1 + (x.shape[-1] - window) // hop_of(window)
        index = np.arange(n_frames)[:, None] * hop_of(window) + np.arange(window)[None, :]
        return x[index]

    return frame


def wav2clip_loss(checkpoint=None) -> DeepFeatureLoss:
    """The chapter's wav2clip loss: not available offline, said plainly."""
    raise AudioError(
        "the wav2clip deep-feature loss needs the Wav2CLIP.pt weights, which the `wav2clip` "
        "package downloads from GitHub at run time; this machine has no internet and dirax "
        "has no PyTorch. Fit without it (the default), or pass deep=DeepFeatureLoss(embed) "
        "with your own JAX embedding function"
        + (
            f" (a local checkpoint {checkpoint!r} cannot be loaded without PyTorch)"
            if checkpoint
            else ""
        )
    )


@dataclass(frozen=True)
class SpectralLoss:
    """The §4.3.2 loss against one target: `terms` -> (3, windows) table, `total` weighted.

    `weights` (one per term of TERMS) are the calibration λ; `calibrate` sets them from a
    batch of term tables (the restarts' initial ones). The deep term joins when `deep` is
    given (its own weight; it is not calibrated)."""

    target: np.ndarray
    rate: int
    windows: tuple[int, ...] = WINDOWS
    weights: np.ndarray = field(default_factory=lambda: np.ones(len(TERMS), np.float32))
    deep: DeepFeatureLoss | None = None
    spectra: tuple[TargetSpectra, ...] = ()

    @classmethod
    def of(cls, target, rate: int, windows: Sequence[int] = WINDOWS, deep=None) -> SpectralLoss:
        target = np.asarray(target, dtype=np.float32)
        windows = tuple(int(w) for w in windows)
        if target.ndim != 1 or target.shape[0] < max(windows):
            raise AudioError(
                f"the target has {target.shape[-1] if target.ndim else 0} samples, fewer than "
                f"the largest STFT window ({max(windows)}); use a clip of at least "
                f"{max(windows) / rate:.3f} s at {rate} Hz"
            )
        spectra = tuple(target_spectra(target, rate, w) for w in windows)
        return cls(target, rate, windows, deep=deep, spectra=spectra)

    def with_weights(self, weights) -> SpectralLoss:
        return _replace(self, weights=np.asarray(weights, np.float32))

    def terms(self, branches, responses: Responses | None = None):
        """(3, windows) table: rows l2, logmel, wasserstein; columns the windows."""
        columns = []
        for ts in self.spectra:
            mag = magnitude(mixed_spectrum(branches, ts.n_fft, responses))
            columns.append(
                jnp.stack(
                    [
                        spectral_l2(mag, ts.mag),
                        log_mel_l2(mag, ts.log_mel, ts.bank),
                        wasserstein_1d(mag, ts.cdf),
                    ]
                )
            )
        return jnp.stack(columns, axis=1)

    def total(self, terms, audio=None, key=None, weights=None):
        """sum_i λ_i sum_w term_i,w / n_terms (+ the deep term's weight x its value); λ are
        `weights` when given (a traced argument), else the calibrated `self.weights`."""
        weights = jnp.asarray(self.weights if weights is None else weights)
        value = jnp.dot(weights, jnp.sum(terms, axis=1)) / len(TERMS)
        if self.deep is not None and audio is not None:
            value = value + self.deep.weight * self.deep(audio, jnp.asarray(self.target), key)
        return value

    def calibrate(self, initial_terms) -> SpectralLoss:
        """λ_i = 1 / median over restarts of term i summed over windows (per target, fixed
        for the fit), so that at the median initialisation every term weighs 1. A term whose
        median is 0 or not finite keeps weight 1."""
        sums = np.sum(np.asarray(initial_terms, dtype=np.float64), axis=-1)  # (R, 3)
        with warnings.catch_warnings():  # every start non-finite: the weights stay 1
            warnings.simplefilter("ignore", RuntimeWarning)
            medians = np.nanmedian(np.where(np.isfinite(sums), sums, np.nan), axis=0)
        ok = np.isfinite(medians) & (medians > 1e-12)
        weights = np.where(ok, 1.0 / np.where(ok, medians, 1.0), 1.0)
        return self.with_weights(weights)

    def selection_score(self, terms):
        """§4.3.3 ranking score: λ-weighted W + L2 + log-mel at the largest window only."""
        column = np.asarray(terms)[..., :, int(np.argmax(self.windows))]
        return column @ np.asarray(self.weights, np.float64)


def _replace(loss: SpectralLoss, **changes) -> SpectralLoss:
    import dataclasses

    return dataclasses.replace(loss, **changes)


__all__ = [
    "OVERLAP",
    "TERMS",
    "WINDOWS",
    "DeepFeatureLoss",
    "SpectralLoss",
    "hann",
    "hop_of",
    "log_mel_l2",
    "magnitude",
    "mel_bands",
    "mel_filterbank",
    "mixed_spectrum",
    "spectral_l2",
    "stft",
    "wasserstein_1d",
    "wav2clip_loss",
]
