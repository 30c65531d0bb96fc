"""Whitening a program trace (spec ch. 6 §2.4, dissertation §6.3.3), fitted on training data.

Sits between `dx.trace` (`dirax.traces`, raw (H, W, N) features) and the networks of
`dirax.learn`: statistics per channel from training renders, applied to every trace at train
and test time, saved next to a model with the trace layout's fingerprint so that a file fitted
to another layout is refused (TraceLayoutError).

Per channel c, over the finite training values:
    discrete     <= 10 distinct finite values: not clamped; [lo, hi] = [min, max]
    otherwise    P0, P1 = the p-th and (100 - p)-th percentiles (p = 5), ±inf left out;
                 [lo, hi] = [P0 - γ (P1 - P0), P1 + γ (P1 - P0)] (γ = 2)
    scale, bias  x' = (clip(x, lo, hi) - lo) / (hi - lo) · 2 - 1 maps [lo, hi] onto [-1, 1]
                 (hi == lo: x' = x - lo, a constant channel maps to 0)
    NaN          -> lo (the text's "low end"), so x' = -1
    apply        x' = scale · x + bias, then clipped to [-2, 2] (values past the training range
                 extrapolate up to one range beyond it); +inf -> 2, -inf -> -2
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dirax.transforms.trace import TraceLayoutError

PERCENTILE = 5.0  # p
GAMMA = 2.0  # γ
DISCRETE_MAX = 10  # a channel with at most this many distinct finite values is not clamped
CLIP = 2.0  # whitened values are clipped to [-CLIP, CLIP]


@dataclass(frozen=True)
class Whitening:
    """Per-channel affine map and clamp range fitted by `fit_whitening`."""

    fingerprint: str  # the TraceLayout.fingerprint it was fitted for
    lo: np.ndarray  # (N,) clamp range and NaN value, raw units
    hi: np.ndarray
    scale: np.ndarray  # (N,) x' = scale * x + bias
    bias: np.ndarray
    discrete: np.ndarray  # (N,) bool: <= 10 distinct values, not clamped

    def apply(self, raw: np.ndarray, fingerprint: str | None = None) -> np.ndarray:
        """Whitened float32 features of the same shape as `raw` (..., N), in [-2, 2]."""
        raise NotImplementedError

    def save(self, path) -> None:
        """Write a small .npz (the arrays, the fingerprint, the constants used)."""
        raise NotImplementedError


def fit_whitening(samples, fingerprint: str, percentile=PERCENTILE, gamma=GAMMA) -> Whitening:
    """Statistics of raw trace renders `samples` ((..., N) array or a list of them)."""
    raise NotImplementedError


def load_whitening(path, fingerprint: str | None = None) -> Whitening:
    """A saved whitening; TraceLayoutError when `fingerprint` is given and differs."""
    raise NotImplementedError
