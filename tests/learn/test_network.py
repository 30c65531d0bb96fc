"""The Fig. 6.3 network (spec §12 Tier A item 8) and one training step (dirax.learn)."""

from __future__ import annotations

import numpy as np
import pytest

from dirax.learn.network import (
    DILATIONS,
    MARGIN,
    RECEPTIVE_FIELD,
    abstract_network,
    build_network,
    conv_layers,
    load_state_arrays,
    matched_width,
    state_arrays,
    weight_count,
)
from dirax.learn.train import predict


@pytest.fixture(scope="module")
def small():
    return build_network(7, 48, seed=0)


def test_thirteen_convolutions_with_the_dilated_stack(small):
    layers = conv_layers(small)
    assert len(layers) == 13
    dilated = [layer.kernel_dilation for layer in layers if tuple(layer.kernel_size) == (3, 3)]
    assert list(dilated) == list(DILATIONS) == [1, 2, 4, 8, 1]
    assert small.reduce.use_bias is False  # layer 1 is linear without bias (spec §3.2)
    assert RECEPTIVE_FIELD == 33


def test_output_is_three_channels_two_margins_smaller(small):
    out = small(np.zeros((2, 2 * MARGIN + 5, 2 * MARGIN + 3, 7), np.float32))
    assert out.shape == (2, 5, 3, 3)


def test_receptive_field_is_33():
    model = build_network(1, 4, seed=1, init=None)  # random taps: every tap is seen
    side = 2 * MARGIN + 1
    x = np.zeros((1, side + 2, side + 2, 1), np.float32)
    outside, corner = x.copy(), x.copy()
    outside[0, 0, 0, 0] = 1.0  # just outside the window of output pixel (1, 1)
    corner[0, 1, 1, 0] = 1.0  # the window's corner
    out = predict(model, np.concatenate([x, outside, corner]))[:, 1, 1]
    assert np.allclose(out[1], out[0])
    assert not np.allclose(out[2], out[0])


@pytest.mark.parametrize(("n_trace", "n_x"), [(202, 5), (400, 5), (60, 9)])
def test_matched_widths_give_equal_weight_counts(n_trace, n_x):
    ours = weight_count(abstract_network(n_trace, 48))
    k = matched_width(n_trace, n_x)
    theirs = weight_count(abstract_network(n_x, k))
    assert abs(theirs - ours) <= n_x + 48  # within one unit of K (spec §12 item 8)


def test_paper_width_for_boids_io():
    # K = 1173 for the I/O baseline (N = 8) matches a per-boid trace of about 1320 (spec §3.5)
    assert matched_width(1320, 8) == 1173


def test_state_round_trip(small):
    arrays = state_arrays(small)
    other = build_network(7, 48, seed=5)
    load_state_arrays(other, arrays)
    x = np.random.default_rng(0).standard_normal((1, 40, 40, 7)).astype(np.float32)
    assert np.allclose(np.asarray(other(x)), np.asarray(small(x)))


def test_training_steps_lower_the_loss_on_a_fixed_batch():
    from dirax.learn.train import new_run, train_step

    rng = np.random.default_rng(0)
    x = rng.standard_normal((2, 2 * MARGIN + 4, 2 * MARGIN + 4, 5)).astype(np.float32)
    y = rng.uniform(0, 1, (2, 4, 4, 3)).astype(np.float32)
    run = new_run("rgb", 5, 16, seed=0, learning_rate=1e-3)
    losses = [train_step(run, x, y) for _ in range(8)]
    assert losses[-1] < 0.8 * losses[0]
