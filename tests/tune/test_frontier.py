"""Pareto ranks and the non-dominated set."""

from __future__ import annotations

import numpy as np

from dirax.tune.frontier import dominates, non_dominated, pareto_ranks


def test_ranks_of_a_known_set():
    pts = [(1.0, 5.0), (2.0, 2.0), (5.0, 1.0), (3.0, 3.0), (4.0, 4.0), (2.0, 2.0), (6.0, 6.0)]
    assert pareto_ranks(pts) == [0, 0, 0, 1, 2, 0, 3]
    assert non_dominated(pts) == [2, 1, 5, 0]  # by time, equal points both kept


def test_front_invariants_on_random_points():
    rng = np.random.default_rng(3)
    pts = [tuple(p) for p in rng.uniform(size=(200, 2)).round(2)]
    front = non_dominated(pts)
    ranks = pareto_ranks(pts)
    assert front and all(ranks[i] == 0 for i in front)
    assert {i for i, r in enumerate(ranks) if r == 0} == set(front)
    for i, p in enumerate(pts):
        if i in front:
            assert not any(dominates(q, p) for q in pts)
        else:
            assert any(dominates(pts[j], p) for j in front)
    for i, p in enumerate(pts):  # a point of rank r > 0 is dominated by one of rank r - 1
        if ranks[i]:
            assert any(ranks[j] == ranks[i] - 1 and dominates(pts[j], p) for j in range(200))
            assert not any(ranks[j] >= ranks[i] and dominates(pts[j], p) for j in range(200))


def test_ranks_depend_only_on_the_order_of_times():
    rng = np.random.default_rng(4)
    pts = [tuple(p) for p in rng.uniform(size=(50, 2))]
    warped = [(e, 10.0 * t**3 + 1.0) for e, t in pts]  # a monotone change of the time axis
    assert pareto_ranks(pts) == pareto_ranks(warped)
