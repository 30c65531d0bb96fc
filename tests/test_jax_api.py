"""dx.jax_function: a custom_vjp JAX function that composes with jit, grad, vmap and optax."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest

import dirax as dx


@dx.program(
    params={
        "c": dx.param((12.0, 9.0), lo=0, hi=24),
        "s": dx.param(4.0, lo=1, hi=10),
        "color": dx.param((1.0, 0.3, 0.2), lo=0, hi=1),
    }
)
def blob(x, y, p):
    d2 = (x - p.c.x) ** 2 + (y - p.c.y) ** 2
    w = dx.exp(-d2 / (p.s * p.s))
    return p.color * w + dx.vec3(0.1) * (1.0 - w)


W, H = 24, 18


def test_forward_matches_render():
    f = dx.jax_function(blob, W, H)
    img = f({"c": jnp.array([11.0, 8.0])})
    want = blob.render(W, H, {"c": (11.0, 8.0)}, backend="numpy")
    assert img.shape == (H, W, 3)
    np.testing.assert_allclose(np.asarray(img), want, atol=1e-5)


def test_grad_matches_program_vjp_and_jit_composes():
    f = dx.jax_function(blob, W, H)
    target = jnp.asarray(blob.render(W, H, {"c": (13.0, 10.0), "s": 5.0}))

    def loss(params):
        return jnp.mean((f(params) - target) ** 2)

    params = {"c": jnp.array([11.0, 8.0]), "s": jnp.array(4.0)}
    g = jax.jit(jax.grad(loss))(params)
    assert g["c"].shape == (2,) and g["s"].shape == ()
    cot = 2 * (np.asarray(f(params)) - np.asarray(target)) / target.size
    want = blob.vjp({"c": (11.0, 8.0), "s": 4.0}, cot)
    np.testing.assert_allclose(np.asarray(g["c"]), want["c"], rtol=1e-4, atol=1e-7)
    np.testing.assert_allclose(float(g["s"]), float(want["s"]), rtol=1e-4, atol=1e-7)

    # and against jax's own autodiff of the same math
    def direct(params):
        x = jnp.arange(W) + 0.5
        y = (jnp.arange(H) + 0.5)[:, None]
        d2 = (x - params["c"][0]) ** 2 + (y - params["c"][1]) ** 2
        w = jnp.exp(-d2 / params["s"] ** 2)[..., None]
        img = jnp.array([1.0, 0.3, 0.2]) * w + 0.1 * (1 - w)
        return jnp.mean((img - target) ** 2)

    gd = jax.grad(direct)(params)
    np.testing.assert_allclose(np.asarray(g["c"]), np.asarray(gd["c"]), rtol=1e-3, atol=1e-7)


def test_vmap_over_a_batch_of_parameters():
    f = dx.jax_function(blob, W, H)
    batch = {"c": jnp.array([[10.0, 8.0], [14.0, 9.0], [12.0, 12.0]])}
    imgs = jax.vmap(f)(batch)
    assert imgs.shape == (3, H, W, 3)
    for i in range(3):
        np.testing.assert_allclose(
            np.asarray(imgs[i]), np.asarray(f({"c": batch["c"][i]})), atol=1e-6
        )
    grads = jax.vmap(jax.grad(lambda p: jnp.sum(f(p))))(batch)
    assert grads["c"].shape == (3, 2)


def test_optax_recovers_a_blob_position():
    f = dx.jax_function(blob, W, H)
    target = jnp.asarray(blob.render(W, H, {"c": (13.0, 10.0)}))
    params = {"c": jnp.array([10.0, 8.0])}
    opt = optax.adam(0.3)
    state = opt.init(params)

    @jax.jit
    def step(params, state):
        loss, g = jax.value_and_grad(lambda p: jnp.mean((f(p) - target) ** 2))(params)
        updates, state = opt.update(g, state)
        return optax.apply_updates(params, updates), state, loss

    for _ in range(150):
        params, state, loss = step(params, state)
    np.testing.assert_allclose(np.asarray(params["c"]), [13.0, 10.0], atol=0.05)


def test_bad_inputs_are_clear_errors():
    f = dx.jax_function(blob, W, H)
    with pytest.raises(dx.ParamError, match="no parameter"):
        f({"radius": 3.0})
    with pytest.raises(dx.ParamError, match="takes 2 value"):
        f({"c": jnp.array([1.0, 2.0, 3.0])})
    with pytest.raises(dx.GradientError, match="supports methods"):
        dx.jax_function(blob, W, H, method="magic")
