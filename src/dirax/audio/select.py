"""Which restarts of a synth fit count (dissertation §4.3.3): Pareto-rank early termination
and the post-convergence selection of the four results a listener hears.

Sits between the fit loop (`audio.procedure`, which calls `terminate` at its checkpoints) and
the outputs (`audio.matching` writes best.wav, best_2.wav ... from `select_results`). Pure NumPy on
small tables, so the same functions replay a logged run post hoc (`simulate_termination`).

Decisions (docs/audio.md, decisions 14 and 15):
- objectives are the three non-deep terms (spectral L2, log-mel L2, W1), each summed over the
  three windows: a 3-objective non-dominated sorting; rank 1 = the non-dominated front;
- the text's threshold `rank > ceil(max_rank)` terminates nothing; the fraction it lost is a
  setting, default 0.75 (0.5 stopped nearly every restart early in short fits): terminate
  rank > ceil(fraction · max_rank) among the running restarts;
- checks at iteration 200, then every 100 (scaled down for short budgets, `check_iterations`);
- terminated restarts are not selected; the selection drops results with L2 at window 2048
  more than 2 x the lowest, then ranks the rest by the λ-weighted W + L2 + log-mel at 2048.
"""

from __future__ import annotations

import math

import numpy as np

TERMINATE_FRACTION = 0.75
FIRST_CHECK, CHECK_EVERY = 200, 100  # iterations (TEXT L1974)
SELECT_FACTOR = 2.0  # drop L2_2048 > 2 x the lowest
TOP = 4


def dominates(a: np.ndarray, b: np.ndarray) -> bool:
    """a dominates b (minimisation): no worse everywhere, strictly better somewhere."""
    return bool(np.all(a <= b) and np.any(a < b))


def pareto_ranks(objectives: np.ndarray) -> np.ndarray:
    """Non-dominated sorting ranks (1 = non-dominated) of the rows of (n, m) `objectives`.

    Fronts are peeled iteratively: the rows no remaining row dominates form the next front.
    Non-finite rows are ranked last, behind every finite one."""
    objectives = np.asarray(objectives, dtype=np.float64)
    n = len(objectives)
    finite = np.all(np.isfinite(objectives), axis=1)
    # dominated[i, j]: row j dominates row i
    le = np.all(objectives[None, :, :] <= objectives[:, None, :], axis=2)
    lt = np.any(objectives[None, :, :] < objectives[:, None, :], axis=2)
    dominated = le & lt & finite[None, :] & finite[:, None]
    ranks = np.zeros(n, dtype=np.int64)
    remaining = finite.copy()
    rank = 0
    while remaining.any():
        rank += 1
        front = remaining & ~np.any(dominated & remaining[None, :], axis=1)
        ranks[front] = rank
        remaining &= ~front
    ranks[~finite] = rank + 1
    return ranks


def check_iterations(iters: int) -> list[int]:
    """The iterations at which early termination is checked: 200, 300, ... below `iters`;
    for budgets under 400 the same pattern scaled to the budget (checks at 10 %, 15 %, ...),
    so short fits still prune."""
    if iters >= 2 * FIRST_CHECK:
        return list(range(FIRST_CHECK, iters, CHECK_EVERY))
    first, every = max(1, iters // 10), max(1, iters // 20)
    return list(range(first, iters, every))


def terminate(objectives: np.ndarray, running: np.ndarray, fraction=TERMINATE_FRACTION):
    """Boolean mask of the restarts to stop now: running ones whose Pareto rank among the
    running is higher than ceil(fraction · max_rank). Non-finite rows always stop."""
    running = np.asarray(running, dtype=bool)
    stop = np.zeros(len(running), dtype=bool)
    if running.sum() < 2:
        return stop
    ranks = pareto_ranks(np.asarray(objectives)[running])
    finite_ranks = ranks[np.all(np.isfinite(np.asarray(objectives)[running]), axis=1)]
    max_rank = int(finite_ranks.max()) if finite_ranks.size else 1
    stop[np.flatnonzero(running)] = ranks > math.ceil(fraction * max_rank)
    return stop


def simulate_termination(logs: np.ndarray, checks, fraction=TERMINATE_FRACTION) -> np.ndarray:
    """Post hoc early termination on logged objectives (iterations, restarts, m): the
    iteration at which each restart would have been stopped (-1: never), replaying
    `terminate` at each check on the restarts still running then."""
    logs = np.asarray(logs)
    stopped_at = np.full(logs.shape[1], -1, dtype=np.int64)
    for it in checks:
        if it >= len(logs):
            break
        running = stopped_at < 0
        stop = terminate(logs[it], running, fraction)
        stopped_at[stop] = it
    return stopped_at


def select_results(l2_2048: np.ndarray, scores: np.ndarray, eligible=None, top: int = TOP):
    """§4.3.3 selection: indices of at most `top` results, best first. Results with
    L2_2048 > SELECT_FACTOR x the lowest (among the eligible, finite ones) are dropped; the
    rest are ordered by `scores` (λ-weighted W + L2 + log-mel at 2048, lower is better)."""
    l2_2048, scores = np.asarray(l2_2048, np.float64), np.asarray(scores, np.float64)
    ok = np.isfinite(l2_2048) & np.isfinite(scores)
    if eligible is not None:
        ok &= np.asarray(eligible, dtype=bool)
    if not ok.any():
        return []
    floor = l2_2048[ok].min()
    kept = np.flatnonzero(ok & (l2_2048 <= SELECT_FACTOR * floor))
    return [int(i) for i in kept[np.argsort(scores[kept], kind="stable")][:top]]


__all__ = [
    "CHECK_EVERY",
    "FIRST_CHECK",
    "SELECT_FACTOR",
    "TERMINATE_FRACTION",
    "TOP",
    "check_iterations",
    "dominates",
    "pareto_ranks",
    "select_results",
    "simulate_termination",
    "terminate",
]
