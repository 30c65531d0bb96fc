"""dx.choice (§4.3.1.2) and the Eq. 4.3a clamp: spec §6.1 tests 7 and 8."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import dirax as dx
from dirax.audio import clamp_rule
from dirax.audio.synth import WAVEFORM_FUNCTIONS

N = 1024
FREQ = 1.0 / 64.0  # cycles per sample


def chooser(names):
    """y[n] = choice over the named waveforms at phase FREQ·t (t in samples)."""
    k = len(names)

    @dx.program(
        params={
            "mu": dx.param((0.5,) * k),
            "sigma": dx.param((0.3,) * k, lo=0.0),
        },
        axes=("t",),
        name=f"choose_{'_'.join(names)}",
    )
    def program(t, p):
        options = [WAVEFORM_FUNCTIONS[w](FREQ * t) for w in names]
        return dx.choice(options, p.mu, p.sigma)

    return program


def waveform(name):
    phase = FREQ * (np.arange(N) + 0.5)
    return {
        "sin": np.sin(2 * np.pi * phase),
        "square": np.where(np.sin(2 * np.pi * phase) >= 0, 1.0, -1.0),
        "triangle": 2 / np.pi * np.arcsin(np.sin(2 * np.pi * phase)),
        "saw": 2 * np.mod(phase + 0.5, 1.0) - 1,
    }[name]


def loss_gradients(program, params, target, method, seed):
    """dL/dparams of L = sum_n (y[n] - target[n])^2, from one forward and one vjp."""
    y = program.render(shape=(N,), params=params, backend="numpy", seed=seed, dtype=np.float64)
    cot = 2.0 * (y - target)
    return program.vjp(params, cot, method=method, backend="numpy", seed=seed)


def test_deterministic_choice_is_argmax_mu():
    program = chooser(["sin", "square", "saw"])
    for best, name in enumerate(["sin", "square", "saw"]):
        mu = np.full(3, 0.1)
        mu[best] = 0.9
        y = program.render(
            shape=(N,), params={"mu": mu, "sigma": np.zeros(3)}, backend="numpy", dtype=np.float64
        )
        np.testing.assert_allclose(y, waveform(name), atol=1e-9)


def test_samples_pick_by_score_and_follow_the_seed():
    program = chooser(["sin", "square"])
    params = {"mu": [0.5, 0.5], "sigma": [0.5, 0.5]}
    a = program.render(shape=(N,), params=params, backend="numpy", seed=1, dtype=np.float64)
    b = program.render(shape=(N,), params=params, backend="numpy", seed=1, dtype=np.float64)
    c = program.render(shape=(N,), params=params, backend="numpy", seed=2, dtype=np.float64)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    picks_square = np.isclose(a, waveform("square")) & ~np.isclose(a, waveform("sin"))
    assert 0.3 < picks_square.mean() < 0.7  # equal means: about half the samples each


def expected_mixture_slope(target_name, other_name, sigma):
    """d/dmu_other of E[L] for two options at equal mu: sum (g_other - g_target)^2 · f_W(0)/sigma,
    W = U_A - U_B triangular on [-2√3, 2√3] with density 1/(2√3) at 0."""
    diff = waveform(other_name) - waveform(target_name)
    return float(np.sum(diff**2)) / (2 * math.sqrt(3.0)) / sigma


@pytest.mark.parametrize("other", ["sin", "triangle"])
def test_categorical_sign_test(other):
    """Target made with B = square; E[dL/dmu_B] < 0 < E[dL/dmu_A] over 32 seeds; AD gives 0."""
    program = chooser([other, "square"])
    target = waveform("square")
    params = {"mu": [0.5, 0.5], "sigma": [0.3, 0.3]}
    grads = [loss_gradients(program, params, target, "adelta", seed) for seed in range(32)]
    mu = np.mean([g["mu"] for g in grads], axis=0)
    sigma = np.array([g["sigma"] for g in grads])
    assert mu[1] < 0 < mu[0], mu
    assert np.all(np.isfinite(sigma))
    reference = expected_mixture_slope("square", other, 0.3)
    assert reference / 3 < mu[0] < reference * 3, (mu[0], reference)
    ad = loss_gradients(program, params, target, "ad", 0)
    assert np.all(ad["mu"] == 0) and np.all(ad["sigma"] == 0)


def test_four_way_choice_pulls_toward_the_target():
    names = ["sin", "square", "triangle", "saw"]
    program = chooser(names)
    target = waveform("saw")
    params = {"mu": [0.5] * 4, "sigma": [0.3] * 4}
    mu = np.mean(
        [loss_gradients(program, params, target, "adelta", s)["mu"] for s in range(32)], axis=0
    )
    # at equal scores every pair trades probability at the same rate, so the expected-mixture
    # slope of choice c is proportional to L_c - mean(L), L_c the loss of playing c throughout
    losses = np.array([np.sum((waveform(w) - target) ** 2) for w in names])
    reference = losses - losses.mean()
    assert mu[3] < 0 < mu[1], mu  # saw (the target) pulled up, square (the farthest) down
    cosine = mu @ reference / (np.linalg.norm(mu) * np.linalg.norm(reference))
    assert cosine > 0.8, (mu, reference)


# --- Eq. 4.3a -----------------------------------------------------------------------------------

INF = float("inf")


@pytest.mark.parametrize(
    ("bound", "theta", "g", "expected"),
    [
        # f = min(theta, C = 1): select(theta < C, g, max(g, 0))
        ("min", 0.5, +1.0, +1.0),
        ("min", 0.5, -1.0, -1.0),
        ("min", 1.5, +1.0, +1.0),  # above the bound, descent lowers theta: back inside
        ("min", 1.5, -1.0, 0.0),  # descent would raise theta further: nothing
        # f = max(theta, C = 1): select(theta > C, g, min(g, 0))
        ("max", 1.5, +1.0, +1.0),
        ("max", 1.5, -1.0, -1.0),
        ("max", 0.5, +1.0, 0.0),
        ("max", 0.5, -1.0, -1.0),  # below the bound, descent raises theta: back inside
    ],
)
def test_clamp_rule_truth_table(bound, theta, g, expected):
    lo, hi = (-INF, 1.0) if bound == "min" else (1.0, INF)
    value, pullback = jax.vjp(
        lambda x: clamp_rule(x, jnp.float32(lo), jnp.float32(hi)), jnp.float32(theta)
    )
    assert float(value) == float(np.clip(theta, lo, hi))
    assert float(pullback(jnp.float32(g))[0]) == expected


def test_clamp_rule_on_a_range_and_plain_ad_differs():
    x = jnp.array([-0.5, 0.2, 1.7], jnp.float32)
    lo, hi = jnp.zeros(3), jnp.ones(3)
    np.testing.assert_allclose(np.asarray(clamp_rule(x, lo, hi)), [0.0, 0.2, 1.0], rtol=1e-6)
    # loss wants f larger everywhere (g = -1): only the low outlier and the inside one move
    grad = jax.grad(lambda v: -jnp.sum(clamp_rule(v, lo, hi)))(x)
    np.testing.assert_array_equal(np.asarray(grad), [-1.0, -1.0, 0.0])
    plain = jax.grad(lambda v: -jnp.sum(jnp.clip(v, lo, hi)))(x)
    np.testing.assert_array_equal(np.asarray(plain), [0.0, -1.0, 0.0])  # dead outside
