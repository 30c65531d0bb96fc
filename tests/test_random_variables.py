"""Random variables on Dirac parameters (§3.3, spec ch2-3 §10 and §13 T12)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest

import dirax as dx
from dirax.shaders import circle


def test_only_dirac_parameters_get_scales():
    rv = dx.with_random_variables(circle)
    names = [p.name for p in rv.params]
    assert names == ["cx", "cy", "r", "color", "cx__scale", "cy__scale", "r__scale"]
    assert rv.noisy == {"cx": (0,), "cy": (0,), "r": (0,)}
    assert "color__scale" not in names
    excluded = dx.with_random_variables(circle, exclude=("r",))
    assert "r__scale" not in [p.name for p in excluded.params]


def test_zero_scale_is_the_clean_program_bit_for_bit():
    rv = dx.with_random_variables(circle)
    params = {"cx": 30.3, "cy": 33.1, "r": 12.2}
    zero = {"cx__scale": 0.0, "cy__scale": 0.0, "r__scale": 0.0}
    clean = circle.render(64, 64, params)
    np.testing.assert_array_equal(rv.render(64, 64, {**params, **zero}, seed=5), clean)
    # the gradient graph differs (theta + 0 * noise), so compare in float64, to rounding
    cot = np.ones((64, 64, 3))
    opts = {"method": "adelta", "backend": "numpy", "dtype": "float64"}
    g_rv = rv.vjp({**params, **zero}, cot, seed=5, **opts)
    g = circle.vjp(params, cot, **opts)
    for k in g:
        np.testing.assert_allclose(g_rv[k], g[k], rtol=1e-12, atol=1e-12)
    assert dx.clean_params({**params, **zero}) == params


def test_noise_is_seeded_and_reaches_the_scales():
    rv = dx.with_random_variables(circle, scale=0.02)
    params = {"cx": 30.3, "cy": 33.1, "r": 12.2}
    a = rv.render(64, 64, params, seed=1)
    np.testing.assert_array_equal(a, rv.render(64, 64, params, seed=1))
    assert not np.array_equal(a, rv.render(64, 64, params, seed=2))
    edge_fuzz = (a[..., 0] > 0).sum() - (circle.render(64, 64, params)[..., 0] > 0).sum()
    assert edge_fuzz != 0
    target = circle.render(64, 64, params)
    cot = 2 * (a - target)
    g = rv.vjp(params, cot, method="adelta", seed=1)
    assert all(np.isfinite(g[f"{k}__scale"]) and g[f"{k}__scale"] != 0 for k in ("cx", "cy", "r"))
    assert all(g[f"{k}__scale"] > 0 for k in ("cx", "cy", "r"))  # less noise = lower loss


@dx.program(
    params={
        "za": dx.param(0.0, lo=-1, hi=1),
        "zb": dx.param(0.3, lo=-1, hi=1),
    }
)
def two_discs(x, y, p):
    """Two overlapping discs with constant depths: the nearer one is drawn in the overlap."""
    in_a = (x - 26.0) ** 2 + (y - 32.0) ** 2 < 14.0**2
    in_b = (x - 38.0) ** 2 + (y - 32.0) ** 2 < 14.0**2
    red, blue = dx.vec3(1.0, 0.0, 0.0), dx.vec3(0.0, 0.0, 1.0)
    overlap = dx.select(p.za >= p.zb, red, blue)  # the same at every pixel: never flips
    colour = dx.select(in_a & in_b, overlap, dx.select(in_a, red, blue))
    return dx.select(in_a | in_b, colour, dx.vec3(0.0))


def test_depth_order_needs_random_variables():
    """T12's Z-order toy: the overlap never shows the depth comparison flip on the grid, so
    without noise d loss / d z is exactly 0; with noise the gradient fixes the order."""
    target = jnp.asarray(two_discs.render(64, 64, {"za": 0.5, "zb": 0.0}))  # A in front
    start = {"za": 0.0, "zb": 0.3}  # B in front
    plain = dx.jax_function(two_discs, 64, 64, method="adelta")
    g = jax.grad(lambda p: jnp.sum((plain(p) - target) ** 2))(start)
    assert float(g["za"]) == 0.0 and float(g["zb"]) == 0.0

    noisy = dx.with_random_variables(two_discs, scale=0.2)
    f = dx.jax_function(noisy, 64, 64, method="adelta")
    opt = optax.adam(0.01)

    @jax.jit
    def step(params, state, seed):
        loss, grads = jax.value_and_grad(lambda q: jnp.mean((f(q, seed) - target) ** 2))(params)
        updates, state = opt.update(grads, state)
        return optax.apply_updates(params, updates), state

    fixed = 0
    for trial in range(5):
        params = {"za": 0.0, "zb": 0.3, "za__scale": 0.2, "zb__scale": 0.2}
        params = {k: jnp.asarray(v) for k, v in params.items()}
        state = opt.init(params)
        for it in range(300):
            params, state = step(params, state, jnp.uint32(1000 * trial + it))
        fixed += float(params["za"]) > float(params["zb"])
    assert fixed >= 4


def test_bad_arguments():
    with pytest.raises(dx.ParamError, match="exclude names no parameter"):
        dx.with_random_variables(circle, exclude=("radius",))
    with pytest.raises(dx.ParamError, match="initial noise scale"):
        dx.with_random_variables(circle, scale=-1.0)
