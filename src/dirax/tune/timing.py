"""Honest timing of compiled evaluators, for the run-time axis of the tuner's Pareto front.

Part of `dirax.tune`. A function is timed after it has been compiled and warmed up: the call
is repeated with a doubling count until one batch takes at least `min_seconds` (0.2 s, spec
§5.2); that batch is run `repeats` times more and the fastest per-call time is returned (the
minimum is the least disturbed by other jobs on a shared machine). JAX dispatches
asynchronously, so each batch waits for its last result (`block_until_ready`). The search
uses timings only through Pareto ranks (see `genetic.py`), and reports them relative to the
unsmoothed program timed the same way.
"""

from __future__ import annotations

import time
from collections.abc import Callable

MIN_SECONDS = 0.2


def _block(value):
    if hasattr(value, "block_until_ready"):
        value.block_until_ready()
    elif isinstance(value, tuple | list):
        for v in value:
            _block(v)
    return value


def _batch(fn, count: int) -> float:
    start = time.perf_counter()
    for _ in range(count):
        result = fn()
    _block(result)
    return time.perf_counter() - start


def time_call(
    fn: Callable[[], object], min_seconds: float = MIN_SECONDS, repeats: int = 2
) -> float:
    """Seconds per call of `fn()` (already compiled or not: the first call is a warm-up)."""
    _block(fn())  # compile / warm caches; not counted
    count = 1
    while (elapsed := _batch(fn, count)) < min_seconds:
        count *= 2
    best = elapsed
    for _ in range(repeats):
        best = min(best, _batch(fn, count))
    return best / count
