"""Gradient-free baselines (CMA-ES, Nelder-Mead, Powell): they lower the error on a circle
target the shader drew itself, stay inside the parameter ranges, record nan-padded
(rows, restarts) trajectories like a fit, compile their evaluation batch once, and refuse bad
settings with a FitError."""

from __future__ import annotations

import numpy as np
import pytest

from dirax.errors import FitError
from dirax.optimize import baselines
from dirax.optimize.baselines import BASELINES, BatchEvaluator, run_baseline, variants
from dirax.optimize.fit import FitConfig, Objective, fit_model
from dirax.optimize.space import ParamSpace, resampled
from dirax.shaders import circle

SIZE = (48, 48)
TRUTH = {"cx": 120.0, "cy": 135.0, "r": 50.0, "color": [0.2, 0.7, 0.9]}


@pytest.fixture(scope="module")
def target():
    return np.asarray(resampled(circle, SIZE).render(*SIZE, TRUTH), dtype=np.float32)


def _check_tables(result, restarts):
    times, errors = result.times, result.errors
    assert times.shape == errors.shape and times.shape[1] == restarts
    for r in range(restarts):
        valid = np.isfinite(errors[:, r])
        n = int(valid.sum())
        assert n >= 1 and valid[:n].all() and not valid[n:].any()  # a prefix, then nan
        assert np.isfinite(times[:n, r]).all() and np.isnan(times[n:, r]).all()
        assert np.all(np.diff(times[:n, r]) >= 0)
        assert np.all(np.diff(errors[:n, r]) <= 0)  # the best so far
        assert result.total[r] == pytest.approx(times[n - 1, r])


@pytest.mark.parametrize("method", list(BASELINES))
def test_each_baseline_lowers_the_error_from_a_random_init(target, method):
    result = run_baseline(
        method, circle, target, size=SIZE, restarts=2, seed=3, time_budget=20.0, max_evals=150
    )
    _check_tables(result, 2)
    for r in range(2):
        n = int(np.isfinite(result.errors[:, r]).sum())
        assert result.errors[n - 1, r] < 0.5 * result.errors[0, r]
    assert result.evaluations.max() <= 150
    assert result.mse == pytest.approx(min(result.restart_mse), rel=1e-3)
    assert set(result.params) == {"cx", "cy", "r", "color"}
    assert result.success["restarts"] == 2
    # the same initialisations as fit(..., random_variables=False)
    space = ParamSpace.of(resampled(circle, SIZE))
    inits = space.random_inits(2, np.random.default_rng(3))
    rendered = [resampled(circle, SIZE).render(*SIZE, space.to_json(t)) for t in inits]
    first = [float(np.mean((np.asarray(im) - target) ** 2)) for im in rendered]
    np.testing.assert_allclose(result.errors[0], first, rtol=1e-4)


class _Recording(BatchEvaluator):
    """A BatchEvaluator that keeps every batch it hands to the compiled executable."""

    made: list = []

    def __init__(self, objective, batch):
        super().__init__(objective, batch)
        _Recording.made.append(self)
        self.batches = []
        compiled = self._fn

        def spy(u, weights, seeds):
            self.batches.append(np.asarray(u))
            return compiled(u, weights, seeds)

        self._fn = spy


@pytest.mark.parametrize("method", ["cma-es", "nelder-mead"])
def test_bounds_are_respected_and_the_batch_is_compiled_once(monkeypatch, method):
    # an all-white target: the best colour sits on its upper bound 1 and r wants to grow past
    # the picture, so the optimisers push against the ranges
    white = np.ones((SIZE[1], SIZE[0], 3), np.float32)
    monkeypatch.setattr(baselines, "BatchEvaluator", _Recording)
    _Recording.made = []
    result = run_baseline(
        method, circle, white, size=SIZE, restarts=2, seed=0, time_budget=20.0, max_evals=300
    )
    [evaluator] = _Recording.made  # one evaluator for all restarts
    assert evaluator.compiles == 1 and result.compiles == 1
    expected_batch = 4 + int(3 * np.log(6)) if method == "cma-es" else 1
    assert result.batch_size == evaluator.batch == expected_batch
    assert len(evaluator.batches) == evaluator.calls > 10
    assert all(b.shape == (expected_batch, 6) for b in evaluator.batches)  # padded
    points = np.concatenate(evaluator.batches)
    assert (points >= evaluator.lo - 1e-6).all() and (points <= evaluator.hi + 1e-6).all()
    assert (result.best_u >= evaluator.lo).all() and (result.best_u <= evaluator.hi).all()
    reached = np.isclose(points.max(axis=0), evaluator.hi, atol=1e-6)
    assert reached[3:].any()  # some colour channel was rendered on its bound, not past it


def test_trajectories_of_restarts_of_different_lengths_are_nan_padded(target, monkeypatch):
    made = []

    class Budgets(baselines._Restart):  # restart k may render 10 + 15 k points
        def __init__(self, evaluator, seconds, max_evals):
            super().__init__(evaluator, seconds, 10 + 15 * len(made))
            made.append(self)

    monkeypatch.setattr(baselines, "_Restart", Budgets)
    result = run_baseline("powell", circle, target, size=SIZE, restarts=3, max_evals=1000)
    _check_tables(result, 3)
    assert result.times.shape == (40, 3)
    assert [int(np.isfinite(result.errors[:, r]).sum()) for r in range(3)] == [10, 25, 40]
    assert list(result.evaluations) == [10, 25, 40]


def test_the_evaluator_pads_and_splits_and_matches_the_objective(target):
    config = FitConfig(size=SIZE, restarts=1, method="ad", random_variables=False)
    objective = Objective(fit_model(circle, config)[1], target, config)
    evaluator = BatchEvaluator(objective, 4)
    rng = np.random.default_rng(1)
    u = objective.space.to_u(objective.space.random_inits(6, rng))
    loss, mse = evaluator(u)  # 6 points: two calls of the 4-point executable
    assert loss.shape == mse.shape == (6,) and evaluator.calls == 2 and evaluator.compiles == 1
    weights = np.ones(objective.loss.n_terms, np.float32)
    want_loss, want_mse = objective.evaluate(u.astype(np.float32), weights, np.zeros(6, np.uint32))
    np.testing.assert_allclose(loss, want_loss, rtol=1e-5)
    np.testing.assert_allclose(mse, want_mse, rtol=1e-5)
    one_loss, _ = evaluator(u[2])
    np.testing.assert_allclose(one_loss, loss[2:3], rtol=1e-6)


def test_variant_sets_match_the_protocol():
    fd, spsa = variants("fd", False, 5, 3), variants("spsa", False, 5, 3)
    assert len(fd) == 10 and len(spsa) == 30
    assert {v.options["fd_step"] for v in fd} == {1e-1, 1e-2, 1e-3, 1e-4, 1e-5}
    kinds = {(v.options["random_variables"], v.options["multiscale"]) for v in spsa}
    assert kinds == {(True, True), (False, True), (False, False)}  # rv, no rv, vanilla
    samples = {(v.options["random_variables"], v.options["spsa_samples"]) for v in spsa}
    assert samples == {(True, 1), (True, 5), (False, 1), (False, 3)}  # half n, scales too
    assert len(variants("fd", True, 5, 3)) == len(variants("spsa", True, 5, 3)) == 2
    assert [len(variants(m, False, 5, 3)) for m in ("ours", "o-wo", "ad", "powell")] == [1] * 4


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"method": "simplex"}, "unknown baseline 'simplex'.*cma-es, nelder-mead, powell"),
        ({"restarts": 0}, "restarts must be at least 1"),
        ({"time_budget": 0.0}, "time_budget must be > 0"),
        ({"time_budget": -1}, "time_budget must be > 0"),
        ({"max_evals": 0}, "max_evals must be a positive integer"),
        ({"popsize": 1}, "population must be at least 2"),
    ],
)
def test_bad_settings_are_fit_errors(target, kwargs, match):
    args = {"method": "cma-es", **kwargs}
    with pytest.raises(FitError, match=match):
        run_baseline(args.pop("method"), circle, target, size=SIZE, **args)
