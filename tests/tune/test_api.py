"""`tune_smoothing` through the Python API (no files): invariants of the result (spec T11)."""

from __future__ import annotations

import pytest

from dirax.tune import TuneError, tune_smoothing
from dirax.tune.frontier import dominates
from dirax.tune.variants import Gene
from tests.tune.programs import tiny

OPTIONS = dict(size=(24, 16), truth_samples=300, supersampling=(2, 4), mc_samples=(2, 4))


def stub_timer(fn, work):
    return 1e-6 * work


def test_front_weakly_dominates_no_aa_and_the_whole_program_mc_variants():
    r = tune_smoothing(tiny, budget=None, population=8, generations=2, timer=stub_timer, **OPTIONS)
    assert r.search.stopped == "generations" and r.search.generations == 2
    assert r.dorn_search is not None and r.dorn_front
    pts = [(m.error, m.time) for m in r.front]
    by_variant = {i.variant: i.score for i in r.archive}
    for gene in (Gene("none"), Gene("mc", 2), Gene("mc", 4)):
        s = by_variant[r.space.uniform(gene)]
        assert any(p == (s.error, s.time) or dominates(p, (s.error, s.time)) for p in pts)
    assert r.front == sorted(r.front, key=lambda m: m.time)
    best = r.pick(max_time=1e9)
    assert best.error == min(m.error for m in r.front)
    assert set(best.rules) == set(r.space.ids)
    image = r.smoothed(best).render(24, 16)
    assert image.shape == (16, 24)


def test_dorn_only_searches_none_and_dorn():
    r = tune_smoothing(
        tiny, budget=None, population=4, generations=2, dorn_only=True, timer=stub_timer, **OPTIONS
    )
    assert {g.rule for i in r.archive for g in i.variant} <= {"none", "dorn"}
    assert r.dorn_search is None and r.dorn_front == r.front


def test_bad_requests():
    with pytest.raises(TuneError, match="budget"):
        tune_smoothing(tiny, budget="soon")
    with pytest.raises(TuneError, match="mc_samples"):
        tune_smoothing(
            tiny,
            budget=None,
            mc_samples=(3,),
            timer=stub_timer,
            **{k: v for k, v in OPTIONS.items() if k != "mc_samples"},
        )
    with pytest.raises(TuneError, match="program or a name"):
        tune_smoothing(42, budget=None)
    with pytest.raises(TuneError, match="sigma must be a positive number"):
        tune_smoothing(tiny, budget=None, sigma=0.0, timer=stub_timer, **OPTIONS)


def test_bad_requests_leave_no_output_folder(tmp_path):
    out = tmp_path / "tune"
    for bad in ({"sigma": -1.0}, {"mc_samples": (3,)}):
        with pytest.raises(TuneError):
            tune_smoothing(tiny, budget=None, out=out, **{**OPTIONS, **bad})
    assert not out.exists()


def test_the_ground_truth_cache_knows_sigma_and_the_parameter_values(tmp_path):
    from dirax.tune.evaluate import Evaluator
    from dirax.tune.variants import Space

    space = Space.of(tiny)
    kw = dict(points=20, truth_samples=50, cache_dir=tmp_path, timer=stub_timer)
    a = Evaluator(tiny, space, (24, 16), **kw)
    b = Evaluator(tiny, space, (24, 16), sigma=1.5, **kw)
    assert a._cache_key() != b._cache_key()
    assert len(list(tmp_path.glob("truth_*.npy"))) == 2
    assert not (a.truth == b.truth).all()  # a wider kernel: another ground truth


def test_a_variant_that_draws_nan_fails_instead_of_scoring(monkeypatch):
    import numpy as np

    from dirax.tune import evaluate
    from dirax.tune.variants import Space

    space = Space.of(tiny)
    ev = evaluate.Evaluator(tiny, space, (24, 16), points=20, truth_samples=50, timer=stub_timer)
    real = ev._evaluator

    def with_nan(fn):
        run = real(fn)
        return lambda points: np.where(np.arange(20)[:, None] == 3, np.nan, run(points))

    monkeypatch.setattr(ev, "_evaluator", with_nan)
    score = ev.score(space.uniform(Gene("gaussian")))
    assert not score.ok and score.error == 1e4
    assert score.failure.startswith("non-finite output at")
