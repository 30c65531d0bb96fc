"""Feature importance (Eq. 6.5, spec §12 Tier A 9) and the trace subsets of §6.6.2."""

from __future__ import annotations

import numpy as np
import pytest

from dirax.errors import LearnError
from dirax.learn.importance import feature_importance, subset


def test_the_feature_a_toy_model_reads_is_the_most_important():
    """A model whose output depends on feature j only: Θ_j is the largest, others ≈ 0."""
    j = 3
    rng = np.random.default_rng(0)
    x = rng.standard_normal((6, 10, 10, 8)).astype(np.float32)
    y = rng.uniform(size=(6, 10, 10, 3)).astype(np.float32)

    def toy(batch):
        return 0.7 * batch[..., j : j + 1] * np.ones(3, np.float32) + 0.1

    theta = feature_importance(toy, x, y)
    assert theta.shape == (8,) and int(np.argmax(theta)) == j
    assert theta[j] > 1e-3 and np.all(np.delete(theta, j) < 1e-7)


def test_the_absolute_value_comes_after_the_spatial_mean():
    """Θ takes |·| of the spatial mean of (∂L/∂z)·z: pixels pulling z up and down cancel.
    Here L = mean((z - y)²) with z = 1 at two pixels and y = 2, 0: ∂L/∂z = -1, +1."""
    x = np.ones((1, 2, 1, 1), np.float32)
    y = np.broadcast_to(np.array([2.0, 0.0]).reshape(1, 2, 1, 1), (1, 2, 1, 3))

    def identity(batch):
        return batch * np.ones(3, np.float32)

    assert feature_importance(identity, x, y.astype(np.float32))[0] == pytest.approx(0.0)
    assert feature_importance(identity, x, np.full_like(y, 3.0, np.float32))[0] > 1.0


def test_subsets():
    theta = np.array([0.0, 0.0, 0.0, 9.0, 1.0, 8.0, 2.0, 7.0, 3.0, 6.0])
    assert subset(theta, "oracle", 5) == (0, 1, 2, 3, 5)
    assert subset(theta, "opponent", 5) == (0, 1, 2, 4, 6)
    assert subset(theta, "uniform", 5) == (0, 1, 2, 4, 6)  # every 2nd, the colour kept
    for rule in ("oracle", "uniform", "opponent"):
        assert len(subset(theta, rule, 4)) == 4
    with pytest.raises(LearnError, match="unknown subset rule"):
        subset(theta, "random", 4)
    with pytest.raises(LearnError, match="between 3 and 10"):
        subset(theta, "oracle", 11)
