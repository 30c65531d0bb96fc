"""Pitch of a sound (YIN) and the octave-error verdict of a match (issue 15, scope 6).

Used by `audio.compare` and benchmarks/synth_compare.py to tell how a result's pitch relates
to its target's: spectral losses are known to land an octave off (DDSP issue #79; Turian &
Henry 2020; Hayes et al. 2023). Written from de Cheveigné & Kawahara's YIN (2002): per frame,
the difference function

    d(τ) = Σ_j (x_j - x_{j+τ})²  =  E_0 + E_τ - 2 r(τ)

(energies of the two windows and their cross-correlation), its cumulative-mean normalised form
d'(τ) = d(τ) · τ / Σ_{k=1..τ} d(k) (d'(0) = 1), the first τ whose d' dips under
YIN_THRESHOLD (followed down to its local minimum; the global minimum when none does), refined
by a parabola through its neighbours. The pitch of the sound is the median of 1/τ over the
frames that are loud (energy over 1 % of the loudest frame's) and periodic (d' < 0.5).
"""

from __future__ import annotations

import math

import numpy as np

F0_RANGE = (50.0, 2000.0)  # Hz: the carrier range of the synth's random starts
FRAME, HOP = 2048, 512
YIN_THRESHOLD = 0.15
PERIODIC = 0.5
PITCH_TOLERANCE = 1.0 / 12.0  # octaves (one semitone)


def _difference(frames: np.ndarray, tau_max: int) -> np.ndarray:
    """d(τ) for τ = 0..tau_max of every frame (F, W + tau_max) -> (F, tau_max + 1)."""
    width = frames.shape[1] - tau_max
    head = frames[:, :width]
    energy0 = np.sum(head**2, axis=1)
    out = np.empty((len(frames), tau_max + 1))
    for tau in range(tau_max + 1):
        shifted = frames[:, tau : tau + width]
        out[:, tau] = energy0 + np.sum(shifted**2, axis=1) - 2 * np.sum(head * shifted, axis=1)
    return np.maximum(out, 0.0)


def _period(cmnd: np.ndarray, tau_min: int) -> tuple[float, float]:
    """(τ refined by a parabola, d' there) of one frame's normalised difference."""
    below = np.flatnonzero(cmnd[tau_min:] < YIN_THRESHOLD)
    if below.size:
        tau = tau_min + int(below[0])
        while tau + 1 < len(cmnd) and cmnd[tau + 1] < cmnd[tau]:
            tau += 1
    else:
        tau = tau_min + int(np.argmin(cmnd[tau_min:]))
    if 0 < tau < len(cmnd) - 1:
        a, b, c = cmnd[tau - 1], cmnd[tau], cmnd[tau + 1]
        bend = a - 2 * b + c
        shift = 0.5 * (a - c) / bend if bend > 0 else 0.0
        return tau + float(np.clip(shift, -1, 1)), float(b)
    return float(tau), float(cmnd[tau])


def estimate_f0(audio, rate: int, f0_range=F0_RANGE) -> float | None:
    """The pitch (Hz) of a mono sound by YIN, or None when no frame is loud and periodic."""
    x = np.asarray(audio, np.float64).reshape(-1)
    tau_min = max(2, int(rate / f0_range[1]))
    tau_max = int(math.ceil(rate / f0_range[0]))
    frame = max(FRAME, 2 * tau_max)
    if len(x) < frame:
        x = np.pad(x, (0, frame - len(x)))
    starts = np.arange(0, len(x) - frame + 1, HOP)
    frames = np.stack([x[s : s + frame] for s in starts])
    loud = np.sum(frames**2, axis=1)
    keep = loud > 0.01 * loud.max() if loud.max() > 0 else np.zeros(len(frames), bool)
    if not keep.any():
        return None
    d = _difference(frames[keep], tau_max)
    cumulative = np.cumsum(d[:, 1:], axis=1)
    taus = np.arange(1, tau_max + 1)
    cmnd = np.ones_like(d)
    cmnd[:, 1:] = d[:, 1:] * taus / np.where(cumulative > 0, cumulative, 1.0)
    periods = [_period(row, tau_min) for row in cmnd]
    f0s = [rate / tau for tau, depth in periods if depth < PERIODIC and tau > 0]
    return float(np.exp(np.median(np.log(f0s)))) if f0s else None


def pitch_verdict(f0: float | None, target_f0: float | None) -> str:
    """'match' (within PITCH_TOLERANCE octaves), 'octave' (that close to a nonzero whole
    number of octaves off, e.g. 'octave +1'), 'off' (elsewhere) or 'unknown' (no pitch)."""
    if f0 is None or target_f0 is None:
        return "unknown"
    octaves = math.log2(f0 / target_f0)
    whole = round(octaves)
    if abs(octaves - whole) > PITCH_TOLERANCE:
        return "off"
    return "match" if whole == 0 else f"octave {whole:+d}"


__all__ = ["PITCH_TOLERANCE", "estimate_f0", "pitch_verdict"]
