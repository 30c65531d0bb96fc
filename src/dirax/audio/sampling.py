"""In-domain parameters: random synth settings whose sound the synth can reproduce exactly.

Two draws. `sample_params(synth, seed)` (target=True) makes a known-parameter *target*: one
waveform per oscillator (mu one-hot, sigma 0), pitch, envelope and filters inside ranges that
give an audible, non-degenerate note. With target=False it is a *random start*: every
parameter uniform in its declared `init=` range (the ranges NSGA-II and the restarts share).
"""

from __future__ import annotations

import math

import numpy as np

from dirax.audio.options import WAVEFORMS
from dirax.audio.registry import OSCILLATORS
from dirax.errors import check_seed

# target ranges narrower than init: audible notes with identifiable parameters
TARGET_RANGES = {
    "carrier_log2hz": (math.log2(110.0), math.log2(880.0)),
    "ratio": (0.5, 4.0),
    "index": (0.0, 3.0),
    "gain": (0.3, 0.8),
    "noise_gain": (0.02, 0.2),
}


def _uniform(rng, lo, hi, size):
    return rng.uniform(np.broadcast_to(lo, (size,)), np.broadcast_to(hi, (size,)))


def random_start(synth, seed: int) -> dict[str, np.ndarray]:
    """Every parameter uniform in its `init` range (else its bounds), one vector per name."""
    rng = np.random.default_rng(check_seed(seed))
    out = {}
    for spec in synth.params:
        init = synth.declarations[spec.name].init
        lo, hi = init if init is not None else (spec.lo, spec.hi)
        out[spec.name] = _uniform(rng, np.asarray(lo, float), np.asarray(hi, float), spec.size)
    return out


def _target_envelope(rng, duration: float) -> tuple[np.ndarray, float]:
    attack = rng.uniform(0.002, 0.1 * duration)
    decay = rng.uniform(0.02, 0.3 * duration)
    sustain = rng.uniform(0.2, 0.9)
    release = rng.uniform(0.02, 0.3 * duration)
    note_off = rng.uniform(0.4, 0.7) * duration
    return np.array([attack, decay, sustain, release]), note_off


def sample_params(synth, seed: int, *, target: bool = True) -> dict[str, np.ndarray]:
    """Known parameters for `synth` (an `AudioProgram`): a target, or a random start."""
    start = random_start(synth, seed)
    if not target:
        return start
    rng = np.random.default_rng(check_seed(seed) + 1)
    out = dict(start)
    for name, (lo, hi) in TARGET_RANGES.items():
        if name in out:
            out[name] = _uniform(rng, lo, hi, out[name].size)
    for osc in OSCILLATORS:
        out[f"{osc}_mu"] = np.eye(len(WAVEFORMS))[rng.integers(len(WAVEFORMS))]
        out[f"{osc}_sigma"] = np.zeros(len(WAVEFORMS))
    for prefix in ("", "noise_"):
        if f"{prefix}adsr" in out:
            out[f"{prefix}adsr"], off = _target_envelope(rng, synth.duration)
            out[f"{prefix}note_off"] = np.array([off])
    for chain in ("fm", "noise"):
        _target_filters(rng, out, chain, synth.rate)
    return out


def _target_filters(rng, out: dict, chain: str, rate: float) -> None:
    """Gentle EQs (±6 dB, Q near 0.7) and an open band, so the note stays identifiable."""
    if f"{chain}_lowpass" not in out:
        return
    for band, (f_lo, f_hi) in {
        "lowshelf": (100.0, 400.0),
        "highshelf": (2000.0, 0.3 * rate),
        "peak": (300.0, 3000.0),
    }.items():
        out[f"{chain}_{band}"] = np.array(
            [math.log2(rng.uniform(f_lo, f_hi)), rng.uniform(-6.0, 6.0), rng.uniform(-1.0, 0.0)]
        )
    out[f"{chain}_lowpass"] = np.array([math.log2(rng.uniform(2000.0, 0.45 * rate))])
    out[f"{chain}_highpass"] = np.array([math.log2(rng.uniform(20.0, 80.0))])
