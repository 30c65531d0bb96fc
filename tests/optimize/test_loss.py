"""The multi-scale loss: term order, stage weights, and that it is differentiable."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from dirax.optimize.loss import (
    BLUR_SIGMAS,
    MultiscaleLoss,
    pyramid_levels,
    stage_length,
    stage_weights,
)


def test_levels_stop_at_a_coarsest_side_of_four():
    assert pyramid_levels(160, 240) == 5  # 160 / 16 = 10
    assert pyramid_levels(32, 48) == 4  # 32 / 8 = 4
    assert pyramid_levels(6, 6) == 1


def test_terms_are_zero_on_the_target_and_the_last_is_the_plain_mse(rng):
    target = rng.uniform(size=(32, 48, 3)).astype(np.float32)
    loss = MultiscaleLoss(target)
    assert loss.n_terms == len(BLUR_SIGMAS) + 4
    np.testing.assert_allclose(loss.terms(target), 0.0, atol=1e-10)
    other = rng.uniform(size=target.shape).astype(np.float32)
    terms = np.asarray(loss.terms(other))
    np.testing.assert_allclose(terms[-1], np.mean((other - target) ** 2), rtol=1e-5)
    # blurring and pooling average noise away: coarse terms are much smaller than the sharp one
    assert terms[0] < terms[-1] / 10


def test_a_shifted_square_is_seen_first_by_the_blurred_terms():
    target = np.zeros((32, 32, 3), np.float32)
    target[8:16, 8:16] = 1.0
    moved = np.roll(target, 8, axis=1)
    terms = np.asarray(MultiscaleLoss(target).terms(moved))
    assert np.all(terms > 0)


def test_stage_weights_and_lengths():
    np.testing.assert_array_equal(stage_weights(2, 5), [1, 1, 1, 0, 0])
    np.testing.assert_array_equal(stage_weights(4, 5, only=True), [0, 0, 0, 0, 1])
    assert stage_length(2000, 9) == 44  # as in the dissertation's protocol
    assert stage_length(10, 9) == 1


def test_loss_is_differentiable(rng):
    target = rng.uniform(size=(16, 16, 3)).astype(np.float32)
    loss = MultiscaleLoss(target)
    weights = jnp.asarray(stage_weights(loss.n_terms - 1, loss.n_terms))
    image = jnp.asarray(rng.uniform(size=target.shape), jnp.float32)
    grad = jax.grad(lambda im: loss(im, weights))(image)
    assert grad.shape == image.shape and np.isfinite(np.asarray(grad)).all()
    assert float(jnp.abs(grad).sum()) > 0
