"""The synth's filters (Figure 4.1): three RBJ biquad EQs and a Butterworth low/high-pass pair
per branch, in series. Not a per-sample program: they run after the program's output.

For the losses they act in the frequency domain (dissertation §4.3.1.4, spec §2.5): the
filtered spectrogram is STFT(branch) · H(e^{jω_k}) per bin, H the product of the five closed-
form responses, evaluated on each STFT's own bin grid (`branch_responses`), in JAX so the loss
differentiates through the filter parameters. For listening and export, `filter_signal` runs
the true time-domain IIR (scipy `sosfilt`). `biquad_filter` is a differentiable time-domain
biquad (lax.scan) for the finetune's impulse path (§4.5).

Biquads (RBJ Audio-EQ-Cookbook): A = 10^(G/40), ω0 = 2π f0/R, α = sin ω0 / (2Q);
H(z) = (b0 + b1 z^-1 + b2 z^-2) / (a0 + a1 z^-1 + a2 z^-2).
Butterworth of order n by the bilinear transform with prewarping (scipy.signal.butter's
design): the analog prototype 1/prod_k (s - p_k), p_k = exp(jπ(2k + n + 1)/(2n)), k = 0..n-1,
evaluated at s = j tan(ω/2)/tan(ω_c/2) (low-pass) or its reciprocal (high-pass), which is
exactly the digital response on the unit circle.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np
from jax import lax

from dirax.audio.registry import EQ_BANDS
from dirax.errors import ParamError

CHAINS = ("fm", "noise")  # output channel c of the program goes through chain CHAINS[c]


def rbj_biquad(kind: str, f0, gain_db, q, rate: float, xp=jnp):
    """(b, a), each (3,), of the RBJ `kind` in lowshelf, highshelf, peak, lowpass, highpass."""
    w0 = 2.0 * math.pi * f0 / rate
    cos_w, alpha = xp.cos(w0), xp.sin(w0) / (2.0 * q)
    big_a = 10.0 ** (gain_db / 40.0)
    if kind == "peak":
        b = (1 + alpha * big_a, -2 * cos_w, 1 - alpha * big_a)
        a = (1 + alpha / big_a, -2 * cos_w, 1 - alpha / big_a)
    elif kind in ("lowshelf", "highshelf"):
        s = 1.0 if kind == "lowshelf" else -1.0  # the high shelf flips the sign of cos w0
        root = 2 * xp.sqrt(big_a) * alpha
        ap, am = big_a + 1, big_a - 1
        b = (
            big_a * (ap - s * am * cos_w + root),
            s * 2 * big_a * (am - s * ap * cos_w),
            big_a * (ap - s * am * cos_w - root),
        )
        a = (ap + s * am * cos_w + root, -s * 2 * (am + s * ap * cos_w), ap + s * am * cos_w - root)
    elif kind in ("lowpass", "highpass"):
        k = (1 - cos_w) / 2 if kind == "lowpass" else (1 + cos_w) / 2
        b = (k, -2 * k if kind == "highpass" else 2 * k, k)
        a = (1 + alpha, -2 * cos_w, 1 - alpha)
    else:
        raise ParamError(f"unknown biquad kind {kind!r}")
    return xp.stack(b), xp.stack(a)


def bins(n_fft: int, xp=jnp):
    """ω_k = 2πk/n_fft, k = 0..n_fft/2: the rfft bin grid."""
    return 2.0 * math.pi * xp.arange(n_fft // 2 + 1) / n_fft


def biquad_response(b, a, n_fft: int, xp=jnp):
    """H(e^{jω_k}) of one biquad on the rfft grid of `n_fft` (complex)."""
    w = bins(n_fft, xp)
    z1, z2 = xp.exp(-1j * w), xp.exp(-2j * w)
    return (b[0] + b[1] * z1 + b[2] * z2) / (a[0] + a[1] * z1 + a[2] * z2)


def butterworth_response(kind: str, cutoff, order: int, rate: float, n_fft: int, xp=jnp):
    """The digital Butterworth low/high-pass response (scipy `butter(order, cutoff, kind)`)."""
    half = bins(n_fft, xp) / 2.0
    sin_h, cos_h = xp.sin(half), xp.cos(half)
    t_c = xp.tan(math.pi * cutoff / rate)
    out = xp.ones_like(half) + 0j
    for k in range(order):
        pole = complex(np.exp(1j * math.pi * (2 * k + order + 1) / (2 * order)))
        if kind == "lowpass":  # 1/(s - p), s = j sin/(t_c cos): times cos/cos, stable at ω = π
            out = out * (t_c * cos_h) / (1j * sin_h - pole * t_c * cos_h)
        else:  # 1/(1/s - p) = s/(1 - p s), s = j sin/(t_c cos): gain prod 1/(-p_k) = 1 at π
            out = out * (1j * sin_h) / (t_c * cos_h - pole * 1j * sin_h)
    return out


def chain_response(values, chain: str, order: int, rate: float, n_fft: int, xp=jnp):
    """H of one branch's chain: the three EQs times the Butterworth pair, on the rfft grid."""
    h = xp.ones(n_fft // 2 + 1) + 0j
    for band in EQ_BANDS:
        v = values[f"{chain}_{band}"]
        b, a = rbj_biquad(band, 2.0 ** v[0], v[1], 2.0 ** v[2], rate, xp)
        h = h * biquad_response(b, a, n_fft, xp)
    for kind in ("lowpass", "highpass"):
        cutoff = 2.0 ** xp.reshape(xp.asarray(values[f"{chain}_{kind}"]), ())
        h = h * butterworth_response(kind, cutoff, order, rate, n_fft, xp)
    return h


def branch_responses(values, options, rate: float, n_fft: int, xp=jnp):
    """(2, n_fft/2 + 1) complex: row c multiplies the STFT of output channel c (FM, noise).
    Without the noise module the noise row is 1 (its channel is zero anyway)."""
    order = options.butterworth_order
    fm = chain_response(values, "fm", order, rate, n_fft, xp)
    noise = (
        chain_response(values, "noise", order, rate, n_fft, xp)
        if options.noise
        else xp.ones_like(fm)
    )
    return xp.stack([fm, noise])


def chain_sos(values, chain: str, order: int, rate: float) -> np.ndarray:
    """The chain as second-order sections (float64) for `scipy.signal.sosfilt`."""
    from scipy import signal

    sections = []
    for band in EQ_BANDS:
        v = np.asarray(values[f"{chain}_{band}"], dtype=np.float64)
        b, a = rbj_biquad(band, 2.0 ** v[0], v[1], 2.0 ** v[2], rate, np)
        sections.append(np.concatenate([b / a[0], a / a[0]]))
    for kind in ("lowpass", "highpass"):
        cutoff = float(2.0 ** np.asarray(values[f"{chain}_{kind}"], dtype=np.float64).reshape(()))
        cutoff = min(cutoff, 0.499 * rate)
        sections.extend(signal.butter(order, cutoff, btype=kind, fs=rate, output="sos"))
    return np.asarray(sections)


def filter_signal(raw: np.ndarray, values, options, rate: float) -> np.ndarray:
    """(N, 2) program output -> (N,) float64: each branch through its time-domain chain, summed."""
    from scipy import signal

    raw = np.asarray(raw, dtype=np.float64)
    out = signal.sosfilt(chain_sos(values, "fm", options.butterworth_order, rate), raw[:, 0])
    if options.noise:
        sos = chain_sos(values, "noise", options.butterworth_order, rate)
        out = out + signal.sosfilt(sos, raw[:, 1])
    return out


def biquad_filter(x, b, a):
    """y = lfilter(b, a, x) along the last axis, differentiable in x, b and a (lax.scan;
    transposed direct form II). For the short time-domain paths (the finetune's impulse)."""
    b, a = b / a[0], a / a[0]

    def step(state, xn):
        s1, s2 = state
        yn = b[0] * xn + s1
        return (b[1] * xn - a[1] * yn + s2, b[2] * xn - a[2] * yn), yn

    x = jnp.moveaxis(jnp.asarray(x), -1, 0)
    zero = jnp.zeros(x.shape[1:], x.dtype)
    _, y = lax.scan(step, (zero, zero), x)
    return jnp.moveaxis(y, 0, -1)
