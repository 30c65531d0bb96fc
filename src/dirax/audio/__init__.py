"""dirax.audio (ch. 4): time-axis programs, the FM synth of Figure 4.1, its filters and the
parameter rules sound matching needs. Sits on the API layer (`dirax.program`), beside
`dirax.optimize`; the fitting half (losses, WAV I/O, targets, `dx.audio.fit`) builds on it.

Interface (see docs/audio.md, "Interface"):

- `fm_synth(options=None, *, rate=16000, **overrides) -> AudioProgram`: the synth as an
  ordinary dirax program over the axis `t` in seconds (`axes=("t",)`); its output is
  `vec2(fm_branch, noise_branch)`, both *before* the filters (the filters are not a per-sample
  program: `filters` applies them, in the frequency domain for losses, in the time domain for
  listening). `AudioProgram.render(samples=N, rate=R, params=...) -> (N,) float32` is the
  filtered, mixed signal; `.branches(...) -> (N, 2)` the unfiltered program output;
  `dx.jax_function(synth, shape=(N,), method="adelta")` the program as a JAX layer.
- `SynthOptions` / `synth_options(mapping)`: the per-target module switches of spec §1
  (exp_release, am, noise, noise_adsr, butterworth_order); unknown keys are an error.
- `sample_params(synth, seed, target=True) -> dict`: in-domain parameters (known-parameter
  targets); `random_start(synth, seed)`: uniform in the declared init ranges;
  `readout(params)`: the deterministic version (every sigma 0); `waveforms(params)`: the
  waveform name chosen per oscillator (argmax of mu).
- `clamp_rule(x, lo, hi)` and `clamp_params(params, program, method)`: Eq. 4.3a as a JAX VJP.
- `filters`: closed-form biquad / Butterworth responses, `branch_responses`, `filter_signal`.

Fitting half (docs/audio.md, "Sound matching"): `fit(synth, target, ...) -> AudioFitResult`,
`load_target` / `write_wav` (soundfile, soxr), `SpectralLoss` (§4.3.2) and the pluggable
`DeepFeatureLoss` slot. `compare(synth, target, ...) -> SynthCompareResult`: Aδ beside AD,
tanh + AD, NSGA-II and CMA-ES at equal wall time (docs/audio.md, "Comparing methods").
"""

from __future__ import annotations

from dirax.audio import filters
from dirax.audio.clamp import clamp_params, clamp_rule
from dirax.audio.compare import SynthCompareResult, compare
from dirax.audio.losses import DeepFeatureLoss, SpectralLoss
from dirax.audio.matching import AudioFitInterrupted, AudioFitResult, fit
from dirax.audio.options import WAVEFORMS, SynthOptions, synth_options
from dirax.audio.sampling import random_start, sample_params
from dirax.audio.synth import AudioProgram, fm_synth, readout, waveforms
from dirax.audio.wav import Target, load_target, write_wav

__all__ = [
    "WAVEFORMS",
    "AudioFitInterrupted",
    "AudioFitResult",
    "AudioProgram",
    "DeepFeatureLoss",
    "SpectralLoss",
    "Target",
    "fit",
    "load_target",
    "write_wav",
    "SynthOptions",
    "clamp_params",
    "clamp_rule",
    "compare",
    "SynthCompareResult",
    "filters",
    "fm_synth",
    "random_start",
    "readout",
    "sample_params",
    "synth_options",
    "waveforms",
]
