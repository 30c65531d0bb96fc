"""The xylophone-style finetune of a fitted FM synth (dissertation §4.4.5, spec §4.5).

After the main fit (`audio.matching.fit`), beside it in the audio pipeline: the noise branch is
swapped for an impulse at the note's onset, filtered in the *time domain* by three RBJ biquad
EQs and a biquad low/high-pass pair (the impulse is not stationary, so the frequency-domain
proxy of §4.3.1.4 does not hold for it, tests/audio/test_filters.py). Every FM-related
parameter is frozen; the impulse's filters, its scale and the original ADSR (warm-started at
the fitted values) are optimised by Adam on the §4.3.2 terms of the first 2048 samples with
windows 128/256/512 at 75 % overlap.

The sound during the finetune (first N = 2048 samples, all causal so the window is exact):

    fm[n]      = conv(gain · ADSR_θ(t_n) · voice(t_n), h_fm)[n]   (h_fm: the frozen FM chain's
                                                                   impulse response, n < N)
    impulse[n] = s · (biquad cascade_φ)(δ[n - n0])
    x[n]       = fm[n] + impulse[n]

voice(t) is the frozen carrier waveform of `audio.synth.voice` (rendered once, forward only);
ADSR_θ is `audio.synth.adsr` as a small dirax program differentiated by AD (the envelope is
C0, TEXT L1991); θ and φ pass the Eq. 4.3a clamp of their declared ranges.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import jax
import jax.numpy as jnp
import numpy as np
import optax
from jax import lax

from dirax.audio.clamp import clamp_params
from dirax.audio.filters import chain_sos, rbj_biquad
from dirax.audio.losses import SpectralLoss, magnitude, spectral_l2, stft
from dirax.audio.options import synth_options
from dirax.audio.registry import CUTOFFS, EQ_BANDS, declarations
from dirax.audio.synth import AudioProgram, adsr, voice
from dirax.dsl.params import param
from dirax.errors import AudioError
from dirax.jax_api import jax_function
from dirax.optimize.space import ParamSpace

SAMPLES = 2048  # TEXT L2045: the loss covers the first 2048 samples
WINDOWS = (128, 256, 512)  # ... with these windows, 75 % overlap (hops 32, 64, 128)
ATTACK_SECONDS = 0.07  # Fig. 4.5 shows the first 0.07 s, window 512, hop 128
ATTACK_WINDOW, ATTACK_HOP = 512, 128
PASS_Q = 1.0 / math.sqrt(2.0)  # Q of the impulse's biquad low/high-pass (decision 21)
ONSET_FRACTION = 0.1  # default onset: the first sample reaching 10 % of the target's peak
ITERS, LEARNING_RATE = 200, 0.02
FINETUNE_KEYS = ("onset", "iters", "learning_rate")


def impulse_declarations(rate: float) -> dict:
    """The impulse's parameters: its scale (either polarity: the impulse adds to the FM branch
    in the time domain) and a filter chain with the noise chain's ranges and neutral start
    (EQs at 0 dB, low-pass at 0.4·rate, high-pass at 20 Hz)."""
    noise = declarations(synth_options(noise=True), rate, 1.0)
    out = {"impulse_gain": param(0.0, lo=-2.0, hi=2.0, scale=1.0)}
    for part in (*EQ_BANDS, *CUTOFFS):
        out[f"impulse_{part}"] = noise[f"noise_{part}"]
    return out


def onset_of(target: np.ndarray, rate: float) -> float:
    """Seconds of the first sample whose magnitude reaches ONSET_FRACTION of the peak (the
    default for the "hand-calibrated" onset of TEXT L2045; `onset=` overrides it)."""
    level = np.abs(np.asarray(target, np.float64))
    return float(np.argmax(level >= ONSET_FRACTION * level.max())) / rate


def impulse_sos(values: dict, rate: float, xp=np):
    """The impulse chain's five biquads as (b, a) pairs: 3 RBJ EQs, biquad LP, biquad HP."""
    sections = []
    for band in EQ_BANDS:
        v = values[f"impulse_{band}"]
        sections.append(rbj_biquad(band, 2.0 ** v[0], v[1], 2.0 ** v[2], rate, xp))
    for kind in CUTOFFS:
        cutoff = 2.0 ** xp.reshape(xp.asarray(values[f"impulse_{kind}"]), ())
        sections.append(rbj_biquad(kind, cutoff, 0.0, PASS_Q, rate, xp))
    return sections


def impulse_signal(values: dict, rate: float, samples: int, onset_sample: int):
    """s · cascade(δ[n - n0]) over `samples` samples, in JAX (differentiable)."""
    x = jnp.zeros(samples).at[onset_sample].set(1.0)
    gain = jnp.reshape(values["impulse_gain"], ())
    return gain * cascade_filter(x, impulse_sos(values, rate, jnp))


def cascade_filter(x, sections):
    """x through biquads in series, y_k = lfilter(b_k, a_k, y_{k-1}), in one lax.scan over
    the samples (transposed direct form II, as `filters.biquad_filter`; one scan per section
    compiled several times slower under a gradient)."""
    b = jnp.stack([bk / ak[0] for bk, ak in sections])  # (K, 3)
    a = jnp.stack([ak / ak[0] for _, ak in sections])

    def step(state, xn):
        s1, s2 = state  # (K,) each
        inputs, outputs = [], []
        for k in range(len(sections)):  # within one sample the sections run in series
            inputs.append(xn)
            xn = b[k, 0] * xn + s1[k]
            outputs.append(xn)
        u, y = jnp.stack(inputs), jnp.stack(outputs)
        return (b[:, 1] * u - a[:, 1] * y + s2, b[:, 2] * u - a[:, 2] * y), xn

    zero = jnp.zeros(len(sections), x.dtype)
    _, out = lax.scan(step, (zero, zero), x)
    return out


def causal_convolution(x, h):
    """y[n] = sum_{k <= n} h[k] x[n - k] for n < len(x): FFT of twice the length (exact)."""
    n = x.shape[-1]
    spectrum = jnp.fft.rfft(x, 2 * n) * jnp.fft.rfft(h, 2 * n)
    return jnp.fft.irfft(spectrum, 2 * n)[:n]


@dataclass
class FinetuneResult:
    """What the finetune found: `params` the synth's parameters with the new ADSR (every
    other value the fit's, bit for bit), `impulse` the impulse's parameters and onset, `audio`
    the full-length sound (FM branch through its time-domain chain + the filtered impulse; the
    noise branch is gone), and the loss of the first 2048 samples before and after."""

    params: dict
    impulse: dict
    onset: float
    audio: np.ndarray
    loss_before: float
    loss_after: float
    terms_before: np.ndarray  # (3, windows) unweighted
    terms_after: np.ndarray
    attack_l2_before: float
    attack_l2_after: float
    losses: np.ndarray  # (iterations,) weighted loss at each step's input
    weights: np.ndarray
    files: dict = field(default_factory=dict)

    def summary(self) -> dict:
        return {
            "onset_s": self.onset,
            "samples": SAMPLES,
            "windows": list(WINDOWS),
            "iterations": int(len(self.losses)),
            "loss_before": self.loss_before,
            "loss_after": self.loss_after,
            "attack_l2_before": self.attack_l2_before,
            "attack_l2_after": self.attack_l2_after,
            "adsr": self.params["adsr"],
            "impulse": self.impulse,
        }


class Finetune:
    """The finetune's pieces for one fitted result: the frozen voice and FM chain, the
    envelope-and-impulse program (its parameters are the optimised ones), the loss."""

    def __init__(self, synth, params: dict, target: np.ndarray, onset: float | None):
        self.synth, self.rate, self.given = synth, synth.rate, params
        self.params = {k: np.asarray(v, np.float64) for k, v in params.items()}
        target = np.asarray(target, np.float32)
        if len(target) < SAMPLES:
            raise AudioError(
                f"the finetune needs at least {SAMPLES} target samples, got {len(target)}"
            )
        self.total = len(target)
        self.onset = onset_of(target, self.rate) if onset is None else float(onset)
        self.onset_sample = round(self.onset * self.rate)
        if not 0 <= self.onset_sample < SAMPLES:
            raise AudioError(
                f"the impulse onset {self.onset:g} s is outside the finetune's first {SAMPLES} "
                f"samples (0 to {SAMPLES / self.rate:.4f} s at {self.rate:g} Hz); give "
                "onset= (--onset SECONDS) inside them"
            )
        self.program = self._program()
        self.space = ParamSpace.of(self.program)
        self.voice = self._voice()  # gain · voice(t), (total,)
        delta = np.zeros(SAMPLES)
        delta[0] = 1.0
        from scipy import signal

        order = synth.options.butterworth_order
        self.fm_sos = chain_sos(self.params, "fm", order, self.rate)
        self.h_fm = jnp.asarray(signal.sosfilt(self.fm_sos, delta), jnp.float32)
        self.envelope = jax_function(self.program, shape=(SAMPLES,), method="ad")
        self.loss = SpectralLoss.of(target[:SAMPLES], int(self.rate), WINDOWS)
        self.target = target
        # the unweighted (3, windows) table of a theta, compiled once
        self.terms = jax.jit(lambda theta: self.loss.terms(self.sound(theta)))

    def _program(self) -> AudioProgram:
        """adsr(t) over the ADSR parameters; note-off and AM frozen at the fit's values; the
        impulse parameters declared (their gradient comes from `impulse_signal`)."""
        options, p = self.synth.options, self.params
        note_off = float(p["note_off"].reshape(-1)[0])
        am = tuple(float(v) for v in p["am"]) if options.am else None

        def envelope(t, q):
            return adsr(t, q.adsr, note_off, exp_release=options.exp_release, am=am)

        declared = {"adsr": self.synth.declarations["adsr"], **impulse_declarations(self.rate)}
        return AudioProgram(
            envelope,
            declared,
            "finetune_envelope",
            rate=self.rate,
            options=options,
            duration=self.synth.duration,
        )

    def _voice(self) -> np.ndarray:
        """gain · voice(t) over the whole clip, forward only (every FM parameter frozen)."""
        sharpness = float(self.synth.options.smooth_waveforms)
        program = AudioProgram(
            lambda t, q: q.gain * voice(t, q, sharpness),
            dict(self.synth.declarations),
            "fm_voice",
            rate=self.rate,
            options=self.synth.options,
            duration=self.synth.duration,
        )
        out = program.branches(self.total, params=self.params)
        return np.asarray(out, np.float64).reshape(-1)

    def start(self) -> np.ndarray:
        """θ at the start: the fitted ADSR, a silent impulse through neutral filters."""
        return self.space.from_dict({"adsr": self.params["adsr"]})

    def sound(self, theta):
        """The first SAMPLES samples of the finetuned sound, in JAX."""
        values = clamp_params(self.space.to_dict(theta), self.program, "adelta")
        envelope = self.envelope(values, 0)
        head = jnp.asarray(self.voice[:SAMPLES], jnp.float32)
        fm = causal_convolution(envelope * head, self.h_fm)
        return fm + impulse_signal(values, self.rate, SAMPLES, self.onset_sample)

    def full_sound(self, theta: np.ndarray) -> np.ndarray:
        """The whole clip: the FM branch through its time-domain chain (scipy) plus the
        impulse through its chain (float64 lfilter), as written to best_finetuned.wav."""
        from scipy import signal

        values = self.values(theta)
        envelope = np.asarray(self.program.branches(self.total, params=values), np.float64)
        envelope = envelope.reshape(-1)
        out = signal.sosfilt(self.fm_sos, envelope * self.voice)
        x = np.zeros(self.total)
        x[self.onset_sample] = _plain(values["impulse_gain"])
        for b, a in impulse_sos(values, self.rate, np):
            x = signal.lfilter(b, a, x)
        return (out + x).astype(np.float32)

    def values(self, theta) -> dict:
        """name -> value in the declared ranges (the forward pass's clamp)."""
        clipped = np.clip(np.asarray(theta, np.float64), self.space.lo, self.space.hi)
        return {k: np.asarray(v) for k, v in self.space.to_dict(clipped).items()}

    def attack_l2(self, audio) -> float:
        """Spectral L2 of the first 0.07 s (Fig. 4.5: window 512, hop 128) against the target."""
        n = max(ATTACK_WINDOW, round(ATTACK_SECONDS * self.rate))
        spectra = [
            magnitude(
                stft(jnp.asarray(x[:n], jnp.float32), ATTACK_WINDOW, ATTACK_HOP, normalized=True)
            )
            for x in (audio, self.target)
        ]
        return float(spectral_l2(*spectra))


def finetune(
    synth,
    params: dict,
    target,
    *,
    onset: float | None = None,
    iters: int = ITERS,
    learning_rate: float = LEARNING_RATE,
    progress: bool = False,
) -> FinetuneResult:
    """Finetune a fitted FM synth's onset (§4.4.5): `params` the fit's deterministic values,
    `target` the working-rate target (array or `Target`), `onset` the impulse's time in
    seconds (default: where the target first reaches 10 % of its peak)."""
    audio_target = getattr(target, "audio", target)
    finetune_options({"onset": onset, "iters": iters, "learning_rate": learning_rate}, synth)
    job = Finetune(synth, params, np.asarray(audio_target), onset)
    return run(job, iters, learning_rate, progress)


def run(job: Finetune, iters: int = ITERS, learning_rate: float = LEARNING_RATE, progress=False):
    """Optimise `job` (`Finetune`) and read the result out: the best θ's parameters, sounds,
    losses before and after."""
    best_u, losses, weights = _optimise(job, iters, learning_rate, progress)
    best = job.space.to_theta(best_u)
    start = job.start()
    before = np.asarray(job.terms(jnp.asarray(start, jnp.float32)))
    after = np.asarray(job.terms(jnp.asarray(best, jnp.float32)))
    values = job.values(best)
    new_params = dict(job.given)
    new_params["adsr"] = [float(v) for v in values["adsr"]]
    audio = job.full_sound(best)
    start_audio = job.full_sound(start)
    impulse = {k: _plain(v) for k, v in values.items() if k.startswith("impulse_")}
    impulse["onset_s"] = job.onset
    calibrated = job.loss.with_weights(weights)
    return FinetuneResult(
        params=new_params,
        impulse=impulse,
        onset=job.onset,
        audio=audio,
        loss_before=float(calibrated.total(jnp.asarray(before))),
        loss_after=float(calibrated.total(jnp.asarray(after))),
        terms_before=before,
        terms_after=after,
        attack_l2_before=job.attack_l2(start_audio),
        attack_l2_after=job.attack_l2(audio),
        losses=losses,
        weights=weights,
    )


def finetune_options(value, synth) -> dict | None:
    """`fit(finetune=...)`: False/None -> None (no finetune), True -> {}, a dict of onset,
    iters, learning_rate -> itself; anything else, or a synth that is not the FM synth, is
    an AudioError naming what to give."""
    if value is None or value is False:
        return None
    options = {} if value is True else value
    if not isinstance(options, dict):
        raise AudioError(f"finetune is True, False or a dict of {FINETUNE_KEYS}, got {value!r}")
    unknown = sorted(set(options) - set(FINETUNE_KEYS))
    if unknown:
        raise AudioError(f"unknown finetune options {unknown}; valid: {list(FINETUNE_KEYS)}")
    if not isinstance(synth, AudioProgram):
        raise AudioError(
            "the finetune swaps the FM synth's noise branch for an impulse; it needs the FM "
            f"synth (SYNTH fm), not {getattr(synth, 'name', synth)!r}"
        )
    iters, rate = options.get("iters", ITERS), options.get("learning_rate", LEARNING_RATE)
    if isinstance(iters, bool) or not isinstance(iters, int) or iters < 1:
        raise AudioError(f"the finetune's iterations are a positive integer, got {iters!r}")
    if not (isinstance(rate, int | float) and math.isfinite(rate) and rate > 0):
        raise AudioError(f"the finetune's learning rate must be > 0, got {rate!r}")
    onset = options.get("onset")
    if onset is not None and not (isinstance(onset, int | float) and onset >= 0):
        raise AudioError(f"the impulse onset is in seconds, >= 0, got {onset!r}")
    return dict(options)


def _optimise(job: Finetune, iters: int, learning_rate: float, progress: bool):
    """Adam on u = θ / scale; the best step input wins (so the loss never ends above the
    start's). The weights calibrate every term to 1 at the start."""
    start_u = jnp.asarray(job.space.to_u(job.start()), jnp.float32)
    start_terms = np.asarray(job.terms(job.space.to_theta(start_u)))
    loss = job.loss.calibrate(start_terms[None])
    weights = np.asarray(loss.weights)
    optimizer = optax.adam(learning_rate)

    def objective(u):
        return loss.total(loss.terms(job.sound(job.space.to_theta(u))))

    @jax.jit
    def step(u, state):
        value, grad = jax.value_and_grad(objective)(u)
        updates, state = optimizer.update(grad, state, u)
        return u + updates, state, value

    from tqdm.auto import tqdm

    u, state = start_u, optimizer.init(start_u)
    best_u, best, losses = start_u, np.inf, []
    for _ in tqdm(range(iters), desc="finetune", unit="it", disable=not progress):
        new_u, state, value = step(u, state)
        value = float(value)
        losses.append(value)
        if math.isfinite(value) and value < best:
            best_u, best = u, value
        u = new_u
    return np.asarray(best_u, np.float64), np.asarray(losses), weights


def _plain(value):
    flat = np.asarray(value, np.float64).reshape(-1)
    return float(flat[0]) if flat.size == 1 else [float(v) for v in flat]


__all__ = [
    "FinetuneResult",
    "cascade_filter",
    "finetune",
    "finetune_options",
    "impulse_declarations",
    "onset_of",
    "run",
]
