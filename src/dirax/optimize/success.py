"""Success metrics of a batch of restarts (dissertation §3.4.1): who succeeded, and when.

A restart succeeds when its recorded error falls below `factor` x the minimum error over all
restarts of the reference method (Aδ with random variables). The median success time is over
the restarts that succeed; the expected time to success resamples restarts with replacement,
adding up the runtime of failures until a success is drawn (a user who restarts until one
works), with the closed form t_succ + (1 - p) / p * t_fail as a cross-check.
"""

from __future__ import annotations

import math

import numpy as np

SUCCESS_FACTOR = 2.0
BOOTSTRAP_DRAWS = 10_000


def success_times(times: np.ndarray, errors: np.ndarray, threshold: float) -> np.ndarray:
    """Per restart, the first time its error is below `threshold` (nan if never).

    `times`, `errors`: (iterations, restarts), nan where a restart no longer ran."""
    below = np.nan_to_num(errors, nan=np.inf) < threshold
    first = np.argmax(below, axis=0)
    hit = below[first, np.arange(errors.shape[1])]
    out = np.full(errors.shape[1], np.nan)
    out[hit] = times[first[hit], np.arange(errors.shape[1])[hit]]
    return out


def expected_time_to_success(
    success: np.ndarray, total: np.ndarray, draws: int = BOOTSTRAP_DRAWS, seed: int = 0
) -> float:
    """Mean of T over `draws` bootstrap runs: draw restarts uniformly, add the runtime of each
    failure (`total`) until a success, then add its success time (nan = failed)."""
    succeeded = np.isfinite(success)
    if not succeeded.any():
        return math.inf
    rng = np.random.default_rng(seed)
    n = len(success)
    results = np.empty(draws)
    for d in range(draws):
        elapsed = 0.0
        while True:
            j = rng.integers(n)
            if succeeded[j]:
                results[d] = elapsed + success[j]
                break
            elapsed += total[j]
    return float(results.mean())


def closed_form_expected_time(success: np.ndarray, total: np.ndarray) -> float:
    """t_succ + (1 - p) / p * t_fail with p the success fraction (inf if none succeeded)."""
    succeeded = np.isfinite(success)
    p = succeeded.mean()
    if p == 0:
        return math.inf
    fail = total[~succeeded].mean() if (~succeeded).any() else 0.0
    return float(success[succeeded].mean() + (1 - p) / p * fail)


def summarize(times, errors, total, threshold: float) -> dict:
    """Success count, median success time and expected time to success of one method."""
    success = success_times(times, errors, threshold)
    ok = np.isfinite(success)
    return {
        "threshold": float(threshold),
        "restarts": int(len(success)),
        "succeeded": int(ok.sum()),
        "median_success_time_s": float(np.median(success[ok])) if ok.any() else None,
        "expected_time_to_success_s": _finite(expected_time_to_success(success, total)),
        "expected_time_closed_form_s": _finite(closed_form_expected_time(success, total)),
        "success_times_s": [None if not math.isfinite(t) else float(t) for t in success],
    }


def _finite(value: float):
    return None if not math.isfinite(value) else value
