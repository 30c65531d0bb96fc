"""The §2.9 gradient-error metric (spec ch2-3 §6, §13 T10) on a white disk, and its bad input."""

from __future__ import annotations

import numpy as np
import pytest

import dirax as dx


@dx.program(
    params={
        "cx": dx.param(32.4, lo=-96, hi=160),
        "cy": dx.param(31.7, lo=-96, hi=160),
        "r": dx.param(20.3, lo=-108, hi=148),
    }
)
def disk(x, y, p):
    return dx.select((x - p.cx) ** 2 + (y - p.cy) ** 2 < p.r**2, 1.0, 0.0)


@pytest.fixture(scope="module")
def errors():
    return dx.metrics.gradient_errors(
        disk,
        methods=("adelta", "ad", "jax", "fd"),
        width=64,
        height=64,
        half_length=1e-3,
        rhs_samples=40_000,
        lhs_samples=4_000,
        steps=(1e-2, 1e-3, 1e-4),
        seed=0,
    )


def test_ad_error_is_the_whole_rhs(errors):
    """Every parameter is Dirac, so AD (and JAX's own autodiff) sees nothing: error = |RHS|."""
    for method in ("ad", "jax"):
        r = errors[method]
        assert not r.lhs.any()
        assert r.mean == pytest.approx(float(np.abs(r.rhs).mean()), rel=1e-12)


def test_adelta_is_near_the_noise_floor_and_far_below_ad(errors):
    ours, ad = errors["adelta"], errors["ad"]
    assert ours.mean <= 3 * ours.noise_floor
    assert ours.mean <= 0.05 * ad.mean


def test_adelta_beats_the_best_finite_difference(errors):
    ours, fd = errors["adelta"], errors["fd"]
    assert set(fd.per_step) == {1e-2, 1e-3, 1e-4}
    assert fd.mean == min(fd.per_step.values())
    assert fd.mean >= 1.5 * ours.mean


def test_adelta_satisfies_the_gradient_theorem_in_total(errors):
    ours = errors["adelta"]
    assert abs(ours.lhs.sum() - ours.rhs.sum()) <= 0.01 * np.abs(ours.rhs).sum()
    assert ours.error_map.shape == (64, 64)


def test_continuous_program_gives_adelta_and_ad_the_same_error():
    @dx.program(params={"a": dx.param(0.3, lo=-1, hi=1), "b": dx.param(0.2, lo=-1, hi=1)})
    def smooth(x, y, p):
        return dx.sin(x * p.a * 0.1 + y * p.b * 0.1)

    res = dx.metrics.gradient_errors(
        smooth, methods=("adelta", "ad"), width=16, height=12, rhs_samples=200, lhs_samples=200
    )
    assert res["adelta"].mean == res["ad"].mean


@pytest.mark.parametrize(
    "options, phrase",
    [
        ({"half_length": 0.0}, "half-length must be > 0"),
        ({"direction": np.zeros(3)}, "nonzero vector"),
        ({"methods": ("magic",)}, "unknown methods"),
        ({"steps": (0.0,)}, "positive number"),
        ({"rhs_samples": 1}, "rhs_samples must be"),
    ],
)
def test_bad_metric_input_is_a_clear_error(options, phrase):
    with pytest.raises(dx.GradientError, match=phrase):
        dx.metrics.gradient_errors(disk, width=8, height=8, **options)
