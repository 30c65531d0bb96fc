"""A step-dependent toy synth for the fit tests: a square tone with a decay, over `t` in
samples at 16 kHz. Its pitch acts only through the square's jumps, so plain AD gets no
gradient for it and Aδ does (spec §6.1 item 15)."""

from __future__ import annotations

import numpy as np

import dirax as dx

RATE = 16000
TRUE = {"f": 330.0, "decay": 4.0}


@dx.program(
    params={
        "f": dx.param(200.0, lo=100.0, hi=800.0, init=(150.0, 700.0)),
        "decay": dx.param(5.0, lo=0.5, hi=20.0, init=(1.0, 12.0)),
    },
    axes=("t",),
)
def square_tone(t, p):
    seconds = t / RATE
    return dx.select(dx.fract(p.f * seconds) < 0.5, 0.5, -0.5) * dx.exp(-p.decay * seconds)


def target(samples: int = 4000) -> np.ndarray:
    return np.asarray(square_tone.render(shape=(samples,), params=TRUE), dtype=np.float32)
