"""Pareto ranks, early termination and the §4.3.3 selection (spec §6.1 item 12)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dirax.audio import select


@pytest.mark.parametrize("seed", range(5))
def test_ranks_equal_pymoo_non_dominated_sorting(seed):
    pymoo = pytest.importorskip("pymoo.util.nds.non_dominated_sorting")
    rng = np.random.default_rng(seed)
    objectives = rng.uniform(size=(40, 3))
    objectives[:5] = np.round(objectives[:5], 1)  # some ties
    fronts = pymoo.NonDominatedSorting().do(objectives)
    expected = np.zeros(len(objectives), dtype=int)
    for rank, front in enumerate(fronts, start=1):
        expected[front] = rank
    np.testing.assert_array_equal(select.pareto_ranks(objectives), expected)


def test_non_finite_rows_rank_last():
    ranks = select.pareto_ranks(np.array([[1.0, 2.0], [np.nan, 0.0], [2.0, 1.0], [3, 3]]))
    assert ranks.tolist() == [1, 3, 1, 2]


def test_check_iterations_follow_the_text():
    assert select.check_iterations(2000) == list(range(200, 2000, 100))
    assert select.check_iterations(100) == list(range(10, 100, 5))


def chain_logs(iterations=400, restarts=6):
    """Restart r's three objectives are (r+1) * c: a chain, rank r + 1 among the running."""
    base = np.arange(1, restarts + 1, dtype=float)[None, :, None]
    return np.broadcast_to(base, (iterations, restarts, 3)).copy()


def test_simulated_termination_stops_the_expected_restarts():
    logs = chain_logs()
    # at 200: ranks 1..6, stop rank > ceil(0.5 * 6) = 3 -> restarts 3, 4, 5;
    # at 300: ranks 1..3 -> stop rank > 2 -> restart 2; later: ranks 1..2 -> stop > 1 -> 1
    stopped = select.simulate_termination(logs, [200, 300, 400, 500], fraction=0.5)
    assert stopped.tolist() == [-1, 400 if len(logs) > 400 else -1, 300, 200, 200, 200]
    stopped = select.simulate_termination(chain_logs(600), [200, 300, 400, 500], fraction=0.5)
    assert stopped.tolist() == [-1, 400, 300, 200, 200, 200]


def test_default_fraction_is_conservative_and_rank_one_never_stops():
    logs = chain_logs(1000, 8)
    stopped = select.simulate_termination(logs, select.check_iterations(1000))
    assert stopped[0] == -1
    # 0.75: at 200 ranks 1..8 -> stop > ceil(6) = 6 -> restarts 6, 7
    assert stopped[6] == stopped[7] == 200 and stopped[5] > 200
    front = np.ones((300, 5, 3))  # all equal: one front, nothing stops
    assert (select.simulate_termination(front, [200]) == -1).all()


def test_the_literal_threshold_terminates_nothing():
    logs = chain_logs()
    assert (select.simulate_termination(logs, [200, 300], fraction=1.0) == -1).all()


def test_selection_drops_twice_the_best_l2_and_ranks_the_rest():
    l2 = np.array([1.0, 2.0, 2.01, 1.5, 0.9, 5.0, np.nan])
    scores = np.array([3.0, 1.0, 0.1, 2.0, 4.0, 0.0, 0.0])
    # floor 0.9 -> keep l2 <= 1.8: restarts 0, 3, 4; ordered by score: 3 (2.0), 0 (3.0), 4
    assert select.select_results(l2, scores) == [3, 0, 4]
    eligible = np.array([True, True, True, True, False, True, True])
    # without 4 the floor is 1.0 -> keep <= 2.0: 0, 1, 3 -> by score 1, 3, 0
    assert select.select_results(l2, scores, eligible) == [1, 3, 0]
    assert len(select.select_results(np.ones(9), np.arange(9.0))) == select.TOP
    assert select.select_results(np.full(3, np.nan), np.zeros(3)) == []


def test_terminate_keeps_a_lone_restart():
    stop = select.terminate(np.array([[5.0, 5, 5], [1, 1, 1]]), np.array([True, False]))
    assert not stop.any()
    assert math.ceil(0.75 * 1) == 1
