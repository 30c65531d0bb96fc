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

import zipfile
import zlib
from dataclasses import dataclass

import numpy as np

from dirax.transforms.trace import TraceLayoutError

PERCENTILE = 5.0  # p
GAMMA = 2.0  # γ
DISCRETE_MAX = 10  # a channel with at most this many distinct finite values is not clamped
CLIP = 2.0  # whitened values are clipped to [-CLIP, CLIP]


FORMAT = "dirax-whitening-1"


@dataclass(frozen=True)
class Whitening:
    """Per-channel affine map and clamp range fitted by `fit_whitening`."""

    fingerprint: str  # the TraceLayout.fingerprint it was fitted for
    lo: np.ndarray  # (N,) clamp range and NaN value, raw units
    hi: np.ndarray
    scale: np.ndarray  # (N,) x' = scale * x + bias
    bias: np.ndarray
    discrete: np.ndarray  # (N,) bool: <= 10 distinct values, not clamped

    def __len__(self) -> int:
        return len(self.lo)

    def check(self, fingerprint: str | None, channels: int | None = None) -> None:
        """Refuse a trace of another layout (TraceLayoutError), saying what to do."""
        if fingerprint is not None and fingerprint != self.fingerprint:
            raise TraceLayoutError(
                f"this whitening was fitted for trace layout {self.fingerprint}, but the trace "
                f"has layout {fingerprint} (another program, target or fill); fit a new one "
                "on raw renders of this trace (TracedProgram.fit_whitening)"
            )
        if channels is not None and channels != len(self):
            raise TraceLayoutError(
                f"this whitening has {len(self)} channels but the trace has {channels}; fit a "
                "new one on raw renders of this trace"
            )

    def apply(self, raw: np.ndarray, fingerprint: str | None = None) -> np.ndarray:
        """Whitened float32 features of the same shape as `raw` (..., N), in [-2, 2]."""
        raw = np.asarray(raw, dtype=np.float32)
        self.check(fingerprint, raw.shape[-1])
        scale, bias = self.scale.astype(np.float32), self.bias.astype(np.float32)
        low = (self.lo * self.scale + self.bias).astype(np.float32)  # -1 (0 when constant)
        with np.errstate(invalid="ignore", over="ignore"):
            out = np.clip(raw * scale + bias, -CLIP, CLIP)
        # inf * 0 (a constant channel) is NaN: such a value lies off the range on its side
        out = np.where(np.isnan(out), np.sign(raw) * CLIP, out)
        return np.where(np.isnan(raw), low, out).astype(np.float32)  # NaN -> the low end

    def save(self, path) -> None:
        """Write a small .npz (the arrays, the fingerprint, the constants used) to a path or an
        open binary file (`rundir.atomic_write` passes one)."""
        if hasattr(path, "write"):
            self._write(path)
            return
        with open(path, "wb") as f:
            self._write(f)

    def _write(self, f) -> None:
        np.savez(
            f,
            format=np.array(FORMAT),
            fingerprint=np.array(self.fingerprint),
            lo=self.lo,
            hi=self.hi,
            scale=self.scale,
            bias=self.bias,
            discrete=self.discrete,
        )


def _channel_range(
    values: np.ndarray, percentile: float, gamma: float
) -> tuple[float, float, bool]:
    """(lo, hi, discrete) of one channel's training values (any shape, raw)."""
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return 0.0, 0.0, True
    distinct = np.unique(finite)
    if len(distinct) <= DISCRETE_MAX:
        return float(distinct[0]), float(distinct[-1]), True
    p0, p1 = np.percentile(finite, [percentile, 100.0 - percentile])
    spread = p1 - p0
    return float(p0 - gamma * spread), float(p1 + gamma * spread), False


def fit_whitening(samples, fingerprint: str, percentile=PERCENTILE, gamma=GAMMA) -> Whitening:
    """Statistics of raw trace renders `samples` ((..., N) array or a list of them)."""
    arrays = [
        np.asarray(s, dtype=np.float64)
        for s in (samples if isinstance(samples, list | tuple) else [samples])
    ]
    if not arrays or any(a.ndim < 1 for a in arrays) or len({a.shape[-1] for a in arrays}) != 1:
        raise TraceLayoutError(
            "fit_whitening takes raw trace renders of one trace, each (..., N) with the same N"
        )
    flat = np.concatenate([a.reshape(-1, a.shape[-1]) for a in arrays])
    n = flat.shape[1]
    lo, hi, discrete = np.zeros(n), np.zeros(n), np.zeros(n, dtype=bool)
    for c in range(n):
        lo[c], hi[c], discrete[c] = _channel_range(flat[:, c], percentile, gamma)
    width = hi - lo
    # x' = 2 (x - lo) / (hi - lo) - 1; a constant channel (hi == lo) is shifted to 0
    scale = np.where(width > 0, 2.0 / np.where(width > 0, width, 1.0), 1.0)
    bias = np.where(width > 0, -lo * scale - 1.0, -lo)
    return Whitening(fingerprint, lo, hi, scale, bias, discrete)


def load_whitening(path, fingerprint: str | None = None) -> Whitening:
    """A saved whitening; TraceLayoutError when `fingerprint` is given and differs."""
    try:
        with np.load(path, allow_pickle=False) as data:
            if str(data["format"]) != FORMAT:
                raise KeyError("format")
            w = Whitening(
                str(data["fingerprint"]),
                *(np.asarray(data[k]) for k in ("lo", "hi", "scale", "bias", "discrete")),
            )
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, zlib.error) as e:
        raise TraceLayoutError(
            f"{path} is not a whitening file written by Whitening.save ({e}); fit one with "
            "TracedProgram.fit_whitening"
        ) from None
    w.check(fingerprint)
    return w
