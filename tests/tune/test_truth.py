"""Scattered-point evaluation, the metric, ground truth and the scoring of variants."""

from __future__ import annotations

import numpy as np
import pytest

import dirax as dx
from dirax.backends import jax as jax_backend
from dirax.compile import compile_graph
from dirax.tune import truth as T
from dirax.tune.evaluate import Evaluator
from dirax.tune.genetic import GAConfig, Search
from dirax.tune.variants import Gene, Space
from tests.tune.programs import colored, tiny

SIZE = (24, 16)


def stub_timer(fn, work):
    """Deterministic 'seconds': proportional to the nodes evaluated per sample."""
    return 1e-6 * work


def test_point_graph_matches_the_grid_render():
    graph = compile_graph(colored)
    pg = T.point_graph(graph, "time")
    pts = T.pixel_points(SIZE, 0.25)
    fn = jax_backend.lower(pg, (SIZE[0] * SIZE[1], 1))
    params = {"time": np.array([0.25])}
    fields, _ = fn(params, pts.inputs(SIZE[0] * SIZE[1], "time"), 0)
    image = np.moveaxis(np.asarray(fields)[:, 0].reshape(3, SIZE[1], SIZE[0]), 0, -1)
    expected = colored.render(*SIZE, {"time": 0.25})
    np.testing.assert_allclose(image, expected, atol=1e-5)


def test_rms_error_clamps_and_counts_nan_as_zero():
    truth = np.array([[0.0, 0.5, 1.0]])
    assert T.rms_error(np.array([[-3.0, 0.5, 7.0]]), truth) == 0.0
    assert T.rms_error(np.array([[np.nan, 0.5, 1.0]]), np.array([[0.0, 0.5, 1.0]])) == 0.0
    assert T.rms_error(np.array([[1.0, 0.5, 1.0]]), truth) == pytest.approx(np.sqrt(1 / 3))


def test_jittered_mean_of_a_linear_function_is_the_function():
    pts = T.random_points((40, 30), 50, seed=0, with_time=False)

    def evaluate(p):
        return np.stack([p.coords[0] + 2 * p.coords[1]])

    mean = T.jittered_mean(evaluate, pts, 4000, 0.5, seed=1, chunk=10_000)
    np.testing.assert_allclose(mean[0], pts.coords[0] + 2 * pts.coords[1], atol=0.05)
    # and of x^2 it is x^2 + sigma^2 (the jitter is Gaussian with sigma 0.5)
    near = T.random_points((2, 2), 50, seed=0, with_time=False)
    sq = T.jittered_mean(lambda p: np.stack([p.coords[0] ** 2]), near, 20_000, 0.5, 2, 100_000)
    np.testing.assert_allclose(sq[0], near.coords[0] ** 2 + 0.25, atol=0.05)


def test_ground_truth_is_cached(tmp_path):
    space = Space(compile_graph(tiny))
    a = Evaluator(tiny, space, SIZE, truth_samples=300, cache_dir=tmp_path, timer=stub_timer)
    files = list(tmp_path.glob("truth_*.npy"))
    assert len(files) == 1
    np.save(files[0], np.full_like(a.truth, 0.25))  # a cached file is read, not recomputed
    b = Evaluator(tiny, space, SIZE, truth_samples=300, cache_dir=tmp_path, timer=stub_timer)
    assert np.all(b.truth == 0.25)


@pytest.fixture(scope="module")
def evaluator():
    space = Space(compile_graph(tiny))
    return Evaluator(tiny, space, SIZE, points=200, truth_samples=2000, timer=stub_timer)


def test_scores_are_relative_to_no_aa(evaluator):
    space = evaluator.space
    none = evaluator.score(space.uniform(Gene("none")))
    gauss = evaluator.score(space.uniform(Gene("gaussian")))
    assert none.ok and gauss.ok
    assert none.error == pytest.approx(1.0, abs=1e-6)  # "none" renders the program itself
    assert gauss.error < 0.8  # smoothing removes a good part of the aliasing
    assert gauss.time > 1.0 and gauss.error_abs == pytest.approx(
        gauss.error * evaluator.reference_error
    )


def test_supersampling_error_falls_with_n(evaluator):
    ss = evaluator.supersampling((2, 8, 64))
    assert [s["n"] for s in ss] == [2, 8, 64]
    assert ss[-1]["error"] < ss[0]["error"] < 1.2
    assert ss[-1]["error"] < 0.5


def test_too_large_variants_fail_cleanly():
    space = Space(compile_graph(tiny))
    ev = Evaluator(tiny, space, SIZE, truth_samples=100, timer=stub_timer, max_nodes=50)
    score = ev.score(space.uniform(Gene("mc", 32)))
    assert not score.ok and "nodes" in score.failure
    assert (score.error, score.time) == (1e4, 1e6)


def test_search_with_real_errors_is_bit_reproducible(evaluator):
    """Errors from real renders, times from the stub: two runs decide identically."""

    def run():
        fresh = Evaluator(
            tiny, evaluator.space, SIZE, points=200, truth_samples=2000, timer=stub_timer
        )
        config = GAConfig(population=10, generations=2, seed=3, mc_samples=(2, 4))
        result = Search(evaluator.space, fresh.score, config).run()
        return [(i.variant, i.score) for i in result.archive]

    assert run() == run()


def test_a_program_without_axes_dependence_is_refused():
    @dx.program(params={"a": dx.param(1.0)})
    def flat(x, y, p):
        return p.a * 0.5 + 0.0 * 1.0

    with pytest.raises(dx.DiraxError, match="nothing to smooth"):
        Space(compile_graph(flat))
