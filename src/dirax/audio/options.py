"""The per-target options of the FM synth (spec §1): which optional modules are on.

Read before tracing: `fm_synth(options)` traces a different program per option set (the
switches are hand-set per target, never optimized, TEXT L1993). An options file is a JSON
object with these keys; `synth_options` rejects unknown keys and bad values with a message
that lists the valid ones.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Mapping
from dataclasses import dataclass

from dirax.errors import ParamError

WAVEFORMS = ("sin", "square", "triangle", "saw")  # the categorical choices, in score order
MODULATORS = 4  # Figure 4.1: one carrier, four modulators
NOISE_ADSR = ("shared", "own")
BUTTERWORTH_ORDERS = (1, 2, 4)
SOFTMAX_TEMPERATURE = 0.2  # smooth_waveforms' mix: softmax(mu / T); mu starts in U[0, 1]


@dataclass(frozen=True)
class SynthOptions:
    """Module switches of Figure 4.1.

    exp_release: the release stage decays as S·exp(-(t - t_off)/tau) instead of linearly.
    am: the attack, decay and sustain stages are multiplied by 1 + depth·sin(2π·rate·t).
    noise: filtered white noise is added (its own filter chain, output channel 1).
    noise_adsr: "shared" (the noise uses the FM branch's ADSR) or "own" (five more params).
    butterworth_order: order of the Butterworth low/high-pass pair (each filter chain).
    smooth_waveforms: 0 (default) plays the sharp waveforms and the stochastic argmax choice.
        K > 0 is the relaxation of today's JAX synths (SynthAX/torchsynth, DiffMoog), kept as
        a baseline (`dirax synth-compare`'s tanh): square = tanh(K·sin 2πφ), saw = the sharp
        ramp times tanh(K·sin(π·s)) with s its phase in [0, 1) (continuous at the wrap), and
        the waveform a softmax(mu / SOFTMAX_TEMPERATURE)-weighted mix instead of a choice.
    """

    exp_release: bool = False
    am: bool = False
    noise: bool = False
    noise_adsr: str = "shared"
    butterworth_order: int = 2
    smooth_waveforms: float = 0.0

    def __post_init__(self):
        for key in ("exp_release", "am", "noise"):
            if not isinstance(getattr(self, key), bool):
                raise ParamError(
                    f"synth option {key!r} is true or false, got {getattr(self, key)!r}"
                )
        if self.noise_adsr not in NOISE_ADSR:
            raise ParamError(
                f"synth option 'noise_adsr' is one of {NOISE_ADSR}, got {self.noise_adsr!r}"
            )
        order = self.butterworth_order
        if isinstance(order, bool) or order not in BUTTERWORTH_ORDERS:
            raise ParamError(
                f"synth option 'butterworth_order' is one of {BUTTERWORTH_ORDERS}, got {order!r}"
            )

        sharpness = self.smooth_waveforms
        number = isinstance(sharpness, int | float) and not isinstance(sharpness, bool)
        if not number or not math.isfinite(sharpness) or sharpness < 0:
            raise ParamError(
                "synth option 'smooth_waveforms' is a sharpness K >= 0 (0: the sharp waveforms; "
                f"e.g. 10: tanh-smoothed square and saw), got {sharpness!r}"
            )

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


OPTION_KEYS = tuple(f.name for f in dataclasses.fields(SynthOptions))


def synth_options(options: SynthOptions | Mapping | None = None, **overrides) -> SynthOptions:
    """Options from a `SynthOptions`, a mapping (e.g. a parsed options file) and keywords."""
    if isinstance(options, SynthOptions):
        base = options.to_dict()
    elif options is None:
        base = {}
    elif isinstance(options, Mapping):
        base = dict(options)
    else:
        raise ParamError(
            f"synth options are a mapping such as {{'noise': true}}, got {type(options).__name__}"
        )
    base.update(overrides)
    unknown = [k for k in base if k not in OPTION_KEYS]
    if unknown:
        hints = []
        for key in unknown:
            close = difflib.get_close_matches(str(key), OPTION_KEYS, n=1)
            hints.append(f"{key!r}" + (f" (did you mean {close[0]!r}?)" if close else ""))
        raise ParamError(
            f"unknown synth option {', '.join(hints)}; the options are: {', '.join(OPTION_KEYS)}"
        )
    return SynthOptions(**base)
