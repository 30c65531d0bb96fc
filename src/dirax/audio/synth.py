"""The FM synth of Figure 4.1 as a dirax program over time, and `AudioProgram`, its renderer.

Sits on the API layer: `fm_synth(options)` traces an ordinary `dirax.Program` over the one axis
`t` in seconds (sample i of a grid at rate R sits at t = (i + 0.5)/R: the grid's sample
centres, `backends.grid`, scaled by the `transforms.resample` pass AXIS -> AXIS/R). Its output
is vec2(FM branch, noise branch) *before* the filters; `dirax.audio.filters` applies those
(frequency domain for the losses, time-domain IIR for listening: spec §2.5).

The voice (phases in cycles; PM form, spec §1.4 and decision 1 of docs/audio.md):

    phi_k(t) = ratio_k · f_c · t,                       k = 1..4, parallel modulators
    m(t)     = sum_k index_k · w_{c_k}(phi_k(t)) / 2π   (index in radians of carrier phase)
    y(t)     = w_{c_0}(f_c · t + m(t)),                 f_c = 2 ** carrier_log2hz
    fm(t)    = gain · ADSR(t) · y(t)

each waveform w_c a `dx.choice` among the phase-aligned sin, square, triangle and saw.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import cast

import numpy as np

from dirax.audio.options import SOFTMAX_TEMPERATURE, WAVEFORMS, SynthOptions, synth_options
from dirax.audio.registry import MIN_STAGE, OSCILLATORS, count, declarations
from dirax.dsl import functions as dx
from dirax.dsl.choice import choice
from dirax.errors import ParamError
from dirax.program import Program, Step
from dirax.transforms.resample import Resample

TWO_PI = 2.0 * math.pi
LN2 = math.log(2.0)


# --- waveforms, aligned so each has a positive fundamental sin(2π phi) (spec §1.4) ------------


def sine(phi):
    return dx.sin(TWO_PI * phi)


def square(phi):
    """+1 where sin(2π phi) >= 0, else -1: the jump's p is sin(2π phi), as spec §2.2 derives."""
    return dx.select(dx.sin(TWO_PI * phi) >= 0.0, 1.0, -1.0)


def triangle(phi):
    """(2/π)·asin(sin 2π phi), written as atan2(sin, |cos|) (asin(s) = atan2(s, sqrt(1-s²)))."""
    return (2.0 / math.pi) * dx.atan2(dx.sin(TWO_PI * phi), dx.abs(dx.cos(TWO_PI * phi)))


def saw(phi):
    """2·fract(phi + ½) - 1: rises through 0 at phi = 0, wraps (jumps by -2) at phi = k + ½."""
    return 2.0 * dx.fract(phi + 0.5) - 1.0


WAVEFORM_FUNCTIONS = {"sin": sine, "square": square, "triangle": triangle, "saw": saw}


# --- the relaxation of today's JAX synths (options.smooth_waveforms = K > 0): a baseline -------


def tanh(x):
    """tanh(x) = 1 - 2 / (exp(2x) + 1), its argument clamped to ±15 (|tanh| = 1 - 2e-13
    there), so exp never overflows; dirax has no tanh op."""
    return 1.0 - 2.0 / (dx.exp(2.0 * dx.clamp(x, -15.0, 15.0)) + 1.0)


def smooth_waveform_functions(sharpness: float) -> dict:
    """SynthAX/torchsynth-style waveforms: square = tanh(K·sin 2πφ); saw = the sharp ramp
    2s - 1 (s = fract(φ + ½)) times tanh(K·sin πs), which is 0 at both ends of the ramp, so
    the product is continuous at the wrap and plain AD differentiates it. Both tend to the
    sharp waveforms away from their jumps as K grows; sin and triangle are continuous as is."""

    def smooth_square(phi):
        return tanh(sharpness * dx.sin(TWO_PI * phi))

    def smooth_saw(phi):
        ramp = dx.fract(phi + 0.5)
        return (2.0 * ramp - 1.0) * tanh(sharpness * dx.sin(math.pi * ramp))

    return {"sin": sine, "square": smooth_square, "triangle": triangle, "saw": smooth_saw}


def softmax_mix(values, mu):
    """sum_c softmax(mu / T)_c · values_c (DiffMoog's and SynthAX's mix of waveforms)."""
    scaled = [m / SOFTMAX_TEMPERATURE for m in mu]
    top = scaled[0]
    for s in scaled[1:]:
        top = dx.max(top, s)
    weights = [dx.exp(s - top) for s in scaled]  # shifted by the max: no overflow
    total, mixed = weights[0], weights[0] * values[0]
    for w, v in zip(weights[1:], values[1:], strict=True):
        total, mixed = total + w, mixed + w * v
    return mixed / total


def oscillator(phi, mu, sigma, sharpness: float = 0.0):
    """The categorical waveform: `dx.choice` over the four waveforms at phase `phi`; with a
    `sharpness` K > 0 the smoothed waveforms' softmax mix instead (sigma unused)."""
    if sharpness > 0:
        table = smooth_waveform_functions(sharpness)
        return softmax_mix(
            [table[w](phi) for w in WAVEFORMS], [mu[c] for c in range(len(WAVEFORMS))]
        )
    return choice([WAVEFORM_FUNCTIONS[w](phi) for w in WAVEFORMS], mu, sigma)


# --- envelope: min/max only (C0, plain AD, TEXT L1991) -------------------------------------------


def adsr(t, stages, note_off, *, exp_release=False, am=None):
    """Linear attack to 1, linear decay to S, S until note-off, then release to 0.

    held = min(t, t_off) freezes the A/D/S part at note-off; the release factor starts at 1
    there: max(1 - e/R, 0) or exp(-e/tau), e = max(t - t_off, 0). With `am` = (rate, depth) the
    A/D/S part is multiplied by 1 + depth·sin(2π·rate·held).
    """
    attack = dx.max(stages[0], MIN_STAGE)
    decay = dx.max(stages[1], MIN_STAGE)
    sustain, release = stages[2], dx.max(stages[3], MIN_STAGE)
    held = dx.min(t, note_off)
    rising = held / attack
    falling = 1.0 - (1.0 - sustain) * (held - attack) / decay
    level = dx.min(rising, dx.max(falling, sustain))
    if am is not None:
        level = level * (1.0 + am[1] * dx.sin(TWO_PI * am[0] * held))
    elapsed = dx.max(t - note_off, 0.0)
    tail = dx.exp(-elapsed / release) if exp_release else dx.max(1.0 - elapsed / release, 0.0)
    return level * tail


def voice(t, p, sharpness: float = 0.0):
    """The carrier's waveform y(t) of the PM voice (unit amplitude, before gain and ADSR);
    `sharpness` > 0: the smoothed waveforms' softmax mix (`smooth_waveforms`)."""
    f_c = dx.exp(LN2 * p.carrier_log2hz)
    modulation = 0.0
    for k, osc in enumerate(OSCILLATORS[1:]):
        phase = p.ratio[k] * f_c * t
        w = oscillator(phase, getattr(p, f"{osc}_mu"), getattr(p, f"{osc}_sigma"), sharpness)
        modulation = modulation + p.index[k] * w
    phase = f_c * t + modulation / TWO_PI
    return oscillator(phase, p.carrier_mu, p.carrier_sigma, sharpness)


def synth_function(options: SynthOptions):
    """The traced function fn(t, p) -> vec2(fm branch, noise branch) for these options."""

    def fm_synth(t, p):
        am = p.am if options.am else None
        envelope = adsr(t, p.adsr, p.note_off, exp_release=options.exp_release, am=am)
        fm = p.gain * envelope * voice(t, p, float(options.smooth_waveforms))
        if not options.noise:
            return dx.vec2(fm, 0.0)
        # white noise of unit variance, one draw per sample and seed (decision 10)
        white = math.sqrt(3.0) * (2.0 * dx.random() - 1.0)
        if options.noise_adsr == "own":
            noise_env = adsr(t, p.noise_adsr, p.noise_note_off, exp_release=options.exp_release)
        else:
            noise_env = envelope
        return dx.vec2(fm, p.noise_gain * noise_env * white)

    return fm_synth


# --- the program and its renderer ----------------------------------------------------------------


class AudioProgram(Program):
    """A dirax program over `t` in seconds, laid out at `rate` samples per second.

    It is an ordinary `Program` (`dx.jax_function(synth, shape=(N,))`, `.vjp`, `.info`), whose
    graph already carries the pass t = (i + 0.5)/rate. `render(samples=, rate=)` returns the
    filtered, mixed sound; `branches` the program's own (unfiltered) output.
    """

    def __init__(self, fn, params, name, *, rate: float, options: SynthOptions, duration: float):
        rate = _checked_rate(rate)
        seconds = cast(Step, Resample((1.0 / rate,)))  # t = (i + 0.5) / rate
        super().__init__(fn, params, ("t",), name, passes=(seconds,))
        self.rate = rate
        self.options = options
        self.duration = duration

    def at_rate(self, rate: float) -> AudioProgram:
        """The same synth laid out at another sample rate (its parameters keep their units)."""
        rate = _checked_rate(rate)
        if rate == self.rate:
            return self
        return fm_synth(self.options, rate=rate, duration=self.duration)

    def branches(self, samples: int, rate=None, params=None, *, backend="jax", seed=0, dtype=None):
        """The program's output over `samples` samples: (N, 2) = (FM branch, noise branch)."""
        program = self if rate is None else self.at_rate(rate)
        return Program.render(
            program,
            shape=(_checked_samples(samples),),
            params=params,
            backend=backend,
            seed=seed,
            dtype=dtype,
        )

    def render(  # type: ignore[override]
        self,
        samples: int | None = None,
        rate=None,
        params=None,
        *,
        backend="jax",
        seed=0,
        dtype=None,
        width=None,
    ) -> np.ndarray:
        """The sound: (N,) float32, both branches through their filter chains (time-domain
        IIR, `filters.filter_signal`) and summed. `samples` defaults to `duration` seconds."""
        from dirax.audio.filters import filter_signal  # scipy loads only when rendering

        program = self if rate is None else self.at_rate(rate)
        if samples is None:
            samples = width if width is not None else round(program.duration * program.rate)
        raw = program.branches(samples, params=params, backend=backend, seed=seed, dtype=dtype)
        values = {k: np.asarray(v) for k, v in program.full_params(params).items()}
        return filter_signal(raw, values, program.options, program.rate).astype(np.float32)

    def full_params(self, params=None) -> dict[str, np.ndarray | float]:
        """Every parameter's value (defaults filled in), scalars as floats, vectors as arrays."""
        from dirax.dsl.params import resolve

        values = resolve(self.params, params, self.name)
        return {
            spec.name: values[spec.name] if spec.is_vector else float(values[spec.name][0])
            for spec in self.params
        }

    @property
    def param_count(self) -> dict[str, int]:
        """Scalar parameters, with and without the score spreads sigma."""
        return {
            "without_sigma": count(self.declarations, with_sigma=False),
            "with_sigma": count(self.declarations, with_sigma=True),
        }


def _checked_rate(rate) -> float:
    ok = isinstance(rate, int | float) and not isinstance(rate, bool) and math.isfinite(rate)
    if not ok or not 1000 <= rate <= 192_000:
        raise ParamError(f"the sample rate is in Hz between 1000 and 192000, got {rate!r}")
    return float(rate)


def _checked_samples(samples) -> int:
    if isinstance(samples, bool) or not isinstance(samples, int | np.integer) or samples < 1:
        raise ParamError(f"samples is a positive number of samples, got {samples!r}")
    return int(samples)


def fm_synth(
    options: SynthOptions | Mapping | None = None,
    *,
    rate: float = 16000,
    duration: float = 1.0,
    **overrides,
) -> AudioProgram:
    """The Figure 4.1 synth for these module `options` (`SynthOptions` or keywords such as
    `noise=True`), laid out at `rate` Hz; `duration` (s) sets the note-off range and the
    default render length."""
    options = synth_options(options, **overrides)
    if not (isinstance(duration, int | float) and 0 < duration <= 60):
        raise ParamError(f"duration is in seconds, in (0, 60], got {duration!r}")
    rate = _checked_rate(rate)
    params = declarations(options, rate, float(duration))
    return AudioProgram(
        synth_function(options),
        params,
        "fm_synth",
        rate=rate,
        options=options,
        duration=float(duration),
    )


def readout(params: Mapping) -> dict:
    """The deterministic synth: every score spread sigma set to 0, so each oscillator plays
    argmax mu at every sample (how a fitted result is read out and exported, decision 3)."""
    out = dict(params)
    for osc in OSCILLATORS:
        key = f"{osc}_sigma"
        if key in out:
            out[key] = np.zeros(len(WAVEFORMS))
    return out


def waveforms(params: Mapping) -> dict[str, str]:
    """oscillator -> the waveform argmax mu picks (ties: the first)."""
    return {
        osc: WAVEFORMS[int(np.argmax(np.asarray(params[f"{osc}_mu"], dtype=float)))]
        for osc in OSCILLATORS
        if f"{osc}_mu" in params
    }
