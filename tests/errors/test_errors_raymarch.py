"""`dx.raymarch` with bad input: clear errors naming the user's line, or, for an SDF that is NaN
at some samples, those samples reported, rendered as misses and given zero gradient."""

from __future__ import annotations

import numpy as np
import pytest

import dirax as dx
from dirax.gradients import gradient_map
from dirax.raymarching import invalid_pixels

W = 24
S = 0.1


def ortho(x, y):
    return dx.vec3((x - W / 2) * S, (W / 2 - y) * S, -3.0), dx.vec3(0.0, 0.0, 1.0)


def program_of(sdf=None, direction=None, **options):
    @dx.program(params={"r": dx.param(0.8)})
    def prog(x, y, p):
        o, d = ortho(x, y)
        f = sdf or (lambda q: dx.length(q) - p.r)
        h = dx.raymarch(f, o, direction(x, y) if direction else d, **options)
        return dx.select(h.hit, 1.0, 0.0)

    return prog


def test_an_sdf_returning_a_vector_is_an_error_at_the_users_line():
    prog = program_of(sdf=lambda q: q * 2.0)
    with pytest.raises(dx.RaymarchError, match=r"returned a vec3.*one\s+signed distance") as info:
        _ = prog.graph
    assert "test_errors_raymarch.py" in str(info.value)
    assert isinstance(info.value, dx.DiraxError)


def test_an_sdf_returning_a_condition_is_an_error():
    with pytest.raises(dx.RaymarchError, match="signed distance"):
        _ = program_of(sdf=lambda q: q.x > 0.0).graph


@pytest.mark.parametrize("steps", [0, -3, 2.5, True])
def test_step_counts_below_one_are_errors(steps):
    with pytest.raises(dx.RaymarchError, match="steps >= 1"):
        _ = program_of(steps=steps).graph


def test_a_constant_zero_direction_is_an_error():
    with pytest.raises(dx.RaymarchError, match="direction has length 0"):
        _ = program_of(direction=lambda x, y: dx.vec3(0.0, 0.0, 0.0)).graph


def test_bad_origin_and_range_are_errors():
    @dx.program(params={"r": dx.param(0.8)})
    def flat(x, y, p):
        h = dx.raymarch(lambda q: dx.length(q) - p.r, dx.vec2(x, y), dx.vec3(0.0, 0.0, 1.0))
        return dx.select(h.hit, 1.0, 0.0)

    with pytest.raises(dx.RaymarchError, match="origin must be a vec3, got a vec2"):
        _ = flat.graph
    with pytest.raises(dx.RaymarchError, match="t_max > t_min"):
        _ = program_of(t_max=0.0).graph


def test_a_zero_direction_at_some_samples_is_invalid_there_and_gets_no_gradient():
    # rays of the left half have direction 0
    prog = program_of(direction=lambda x, y: dx.vec3(0.0, 0.0, dx.select(x < W / 2, 0.0, 1.0)))
    bad = invalid_pixels(prog, W, W)
    assert bad[:, : W // 2].all() and not bad[:, W // 2 :].any()
    grads = gradient_map(prog, {}, "r", (W, W), backend="numpy")
    assert np.isfinite(grads).all() and np.all(grads[bad] == 0.0)


@pytest.mark.filterwarnings("error::dirax.NonFiniteWarning")
@pytest.mark.parametrize("backend", ["numpy", "jax"])
@pytest.mark.parametrize("method", ["adelta", "ad"])
def test_a_nan_sdf_at_some_samples_is_reported_and_never_makes_a_nan_gradient(method, backend):
    """The SDF is NaN below y = -0.5 (0 * log of a negative number): those rays are invalid.
    The render is finite (they are misses), `invalid_pixels` reports them, and the gradient is
    finite, with zero density at them."""

    def sdf(q):
        return dx.length(q) - 0.8 + 0.0 * dx.log(q.y + 0.5)

    prog = program_of(sdf=sdf)
    img = prog.render(W, W, backend="numpy")
    bad = invalid_pixels(prog, W, W)
    assert bad.sum() == W * 7 and bad[-1].all() and not bad[0].any()  # rows with y < -0.5
    assert np.all(img[bad] == 0.0)
    grads = prog.vjp({}, np.ones((W, W), np.float32), method=method, backend=backend)
    assert np.isfinite(float(grads["r"]))
    density = gradient_map(prog, {}, "r", (W, W), method=method, backend=backend)
    assert np.isfinite(density).all() and np.all(density[bad] == 0.0)
