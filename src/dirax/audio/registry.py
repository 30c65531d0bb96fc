"""The FM synth's parameter registry: names, defaults, bounds, init ranges (spec §1.2-1.3).

Every parameter is declared with `dx.param`, so the program carries its own registry: `lo`/`hi`
are the hard bounds Eq. 4.3a clamps to (`clamp_params`), `init=` is where random restarts and
NSGA-II draw from (the same ranges for every method, spec §7.2). Frequencies and Q are in log2
units (octaves), so a normalized optimizer step is a musical interval everywhere in the range.

Names (oscillator k in OSCILLATORS: carrier, mod1..mod4):
  carrier_log2hz               carrier frequency f_c = 2**carrier_log2hz Hz
  ratio (4), index (4)         modulator k runs at ratio[k-1]·f_c, phase offset index[k-1]·w/2π
  {osc}_mu (4), {osc}_sigma (4) score mean/spread of the waveforms sin, square, triangle, saw
  fm_lowshelf, fm_highshelf, fm_peak (3 each: log2 Hz, gain dB, log2 Q), fm_lowpass,
  fm_highpass (log2 Hz): the FM branch's filter chain (applied by `dirax.audio.filters`)
  adsr (attack s, decay s, sustain level, release s — the time constant tau when exp_release),
  note_off (s), gain (linear)
  am (rate Hz, depth)                                         only with options.am
  noise_gain, noise_lowshelf ... noise_highpass              only with options.noise
  noise_adsr (4), noise_note_off                             only with noise_adsr="own"
"""

from __future__ import annotations

import math

from dirax.audio.options import MODULATORS, WAVEFORMS, SynthOptions
from dirax.dsl.params import Param, param

OSCILLATORS = ("carrier", *(f"mod{k}" for k in range(1, MODULATORS + 1)))
EQ_BANDS = ("lowshelf", "highshelf", "peak")
CUTOFFS = ("lowpass", "highpass")
LOG2_Q = (math.log2(0.1), math.log2(10.0))
LOG2_MIN_HZ = math.log2(20.0)
MIN_STAGE = 1e-4  # s: the shortest ADSR stage, so t / attack never divides by zero


def _filter_chain(prefix: str, rate: float) -> dict[str, Param]:
    """Three RBJ biquads (log2 f, gain dB, log2 Q) and the Butterworth pair (log2 cutoff)."""
    top = math.log2(0.45 * rate)
    centre = {"lowshelf": 200.0, "highshelf": min(4000.0, 0.3 * rate), "peak": 1000.0}
    out = {
        f"{prefix}_{band}": param(
            (math.log2(centre[band]), 0.0, -0.5),
            lo=(LOG2_MIN_HZ, -24.0, LOG2_Q[0]),
            hi=(top, 24.0, LOG2_Q[1]),
            init=((LOG2_MIN_HZ, -12.0, LOG2_Q[0]), (top, 12.0, LOG2_Q[1])),
            scale=8.0,
        )
        for band in EQ_BANDS
    }
    nyquist_edge = math.log2(0.49 * rate)  # cutoffs inside (0, Nyquist): TEXT L1946
    out[f"{prefix}_lowpass"] = param(
        math.log2(0.4 * rate), lo=LOG2_MIN_HZ, hi=nyquist_edge, init=(math.log2(200.0), top)
    )
    out[f"{prefix}_highpass"] = param(
        LOG2_MIN_HZ, lo=math.log2(10.0), hi=nyquist_edge, init=(LOG2_MIN_HZ, math.log2(2000.0))
    )
    return out


def _envelope(prefix: str, duration: float) -> dict[str, Param]:
    return {
        # stage times bounded below by the synth's own guard max(stage, MIN_STAGE), not by 0:
        # at a bound of 0 the guard hides the stage from the loss, so Eq. 4.3a would get no
        # gradient to bring an out-of-range time back (spec §6.1 item 16)
        f"{prefix}adsr": param(
            (0.01, 0.1, 0.7, 0.2),
            lo=(MIN_STAGE, MIN_STAGE, 0.0, MIN_STAGE),
            hi=(1.0, 2.0, 1.0, 5.0),
            init=((0.0, 0.0, 0.0, 0.0), (1.0, 2.0, 1.0, 2.0)),
            scale=0.5,
        ),
        f"{prefix}note_off": param(
            0.5 * duration, lo=0.0, hi=max(duration, 1e-3) * 2.0, init=(0.0, duration)
        ),
    }


def declarations(options: SynthOptions, rate: float, duration: float) -> dict[str, Param]:
    """The synth's parameters for these options, in a fixed order."""
    params: dict[str, Param] = {
        "carrier_log2hz": param(
            math.log2(220.0),
            lo=LOG2_MIN_HZ,
            hi=math.log2(0.45 * rate),
            init=(math.log2(50.0), math.log2(min(2000.0, 0.2 * rate))),
        ),
        "ratio": param((1.0, 2.0, 3.0, 4.0), lo=0.0, hi=16.0, init=(0.25, 12.0)),
        "index": param((1.0, 0.0, 0.0, 0.0), lo=0.0, hi=20.0, init=(0.0, 10.0)),
    }
    for osc in OSCILLATORS:  # default: every oscillator a sine, chosen deterministically
        params[f"{osc}_mu"] = param((1.0, 0.0, 0.0, 0.0), init=(0.0, 1.0))
        params[f"{osc}_sigma"] = param((0.0,) * len(WAVEFORMS), lo=0.0, hi=4.0, init=(0.3, 1.0))
    params.update(_filter_chain("fm", rate))
    params.update(_envelope("", duration))
    params["gain"] = param(0.5, lo=0.0, hi=2.0, init=(0.1, 1.0))
    if options.am:
        params["am"] = param((5.0, 0.3), lo=0.0, hi=(20.0, 1.0), init=((0.0, 0.0), (20.0, 1.0)))
    if options.noise:
        params["noise_gain"] = param(0.1, lo=0.0, hi=1.0, init=(0.0, 1.0))
        params.update(_filter_chain("noise", rate))
        if options.noise_adsr == "own":
            params.update(_envelope("noise_", duration))
    return params


def count(declared: dict[str, Param], *, with_sigma: bool) -> int:
    """Number of scalar parameters; the 40-70 of TEXT L1993 counts one score per choice (mu)
    and, we read, not the spreads (with them the full synth has 20 more)."""
    return sum(
        len(d.default) for k, d in declared.items() if with_sigma or not k.endswith("_sigma")
    )
