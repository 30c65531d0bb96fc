"""The fitting loop: it lowers the error by every method, respects ranges, drops restarts
that go non-finite and keeps the others going."""

from __future__ import annotations

import numpy as np
import pytest

import dirax as dx
from dirax.errors import FitError
from dirax.optimize.fit import FitConfig
from dirax.optimize.session import fit
from dirax.optimize.space import resampled
from dirax.shaders import circle

SIZE = (32, 32)
TRUTH = {"cx": 120.0, "cy": 136.0, "r": 52.0, "color": (0.2, 0.6, 0.9)}


@pytest.fixture(scope="module")
def target():
    return resampled(circle, SIZE).render(*SIZE, TRUTH)


@pytest.mark.parametrize("method", ["adelta", "fd", "spsa"])
def test_every_method_lowers_the_error(target, method):
    extra = {"spsa_samples": 4} if method == "spsa" else {}
    result = fit(
        circle, target, restarts=3, iters=300, seed=3, method=method, progress=False, **extra
    )
    # each restart's best clean error against its start, averaged over the restarts
    gain = np.mean(np.nanmin(result.errors, axis=0) / result.errors[0])
    assert gain < 0.75, (method, gain)
    assert result.mse_1spp == pytest.approx(np.nanmin(result.errors), rel=1e-4)
    assert result.errors.shape == result.times.shape == (len(result.history["iteration"]), 3)
    assert np.all(np.diff(result.times[:, 0][np.isfinite(result.times[:, 0])]) >= 0)


def test_aδ_fits_the_circle_and_ad_does_not_move_its_edge(target):
    ours = fit(circle, target, restarts=4, iters=400, seed=0, progress=False, prune=False)
    assert ours.psnr > 20, ours.psnr
    plain = fit(circle, target, restarts=4, iters=400, seed=0, method="ad", progress=False)
    # AD sees no jump: only the colour can move, so it cannot match the disk
    assert ours.mse < 0.5 * plain.mse, (ours.mse, plain.mse)


def test_parameters_stay_in_their_declared_ranges(target):
    result = fit(
        circle, target, restarts=2, iters=40, learning_rate=0.5, progress=False, prune=False
    )
    for spec in circle.params:
        value = np.atleast_1d(result.params[spec.name])
        assert np.all(value >= np.asarray(spec.lo) - 1e-4) and np.all(
            value <= np.asarray(spec.hi) + 1e-4
        )


@dx.program(
    params={
        "r": dx.param(10.0, lo=2.0, hi=16.0),
        "bad": dx.param(0.5, lo=-1.0, hi=1.0),
    }
)
def fragile(x, y, p):
    """A disk whose brightness is log(bad): NaN wherever `bad` starts below zero."""
    dist = dx.length(dx.vec2(x - 16.0, y - 16.0))
    return dx.vec3(dx.select(dist < p.r, 0.5 + 0.0 * dx.log(p.bad), 0.0))


def test_a_restart_that_goes_non_finite_is_dropped_and_the_others_go_on():
    fragile.default_size = SIZE
    target = fragile.render(*SIZE, {"r": 8.0, "bad": 0.5})
    result = fit(fragile, target, restarts=6, iters=30, seed=1, progress=False, prune=False)
    dropped = [i for i, s in enumerate(result.status) if s == "dropped"]
    assert dropped and len(dropped) < 6
    assert result.best_restart not in dropped
    assert np.isfinite(result.mse)
    assert result.summary()["restarts_dropped"] == dropped


def test_bad_settings_are_clear_errors(target):
    with pytest.raises(FitError, match="restarts must be at least 1"):
        fit(circle, target, restarts=0, progress=False)
    with pytest.raises(FitError, match="method"):
        fit(circle, target, method="newton", progress=False)
    with pytest.raises(FitError, match="unknown options \\['lr'\\]"):
        fit(circle, target, lr=0.1, progress=False)
    with pytest.raises(FitError, match="learning rate"):
        FitConfig(size=SIZE, learning_rate=0.0).validate()

    @dx.program(params={})
    def constant(x, y, p):
        return dx.vec3(0.5)

    with pytest.raises(FitError, match="no parameters"):
        fit(constant, target, progress=False)
