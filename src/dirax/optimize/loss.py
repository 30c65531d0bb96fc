"""The multi-scale L2 loss of shader fitting (dissertation §3.4.1) and its stage schedule.

Terms, from most blurred to sharpest: the coarsest pyramid level blurred by Gaussians of
sigma 5, 2, 1 and 0.5 pixels, then every pyramid level (2x2 average pooling, coarsest first)
up to the full resolution, each a mean squared error against the target's own term. Stage k
optimises the sum of the first k terms; one alternation walks k from 1 to all terms, and the
iteration budget holds several alternations, so every restart first matches the picture's
coarse layout and then sharpens it. Everything here is jnp and traceable (jit, vmap, grad).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

BLUR_SIGMAS = (5.0, 2.0, 1.0, 0.5)
MAX_LEVELS = 5  # full resolution down to 1/16
MIN_COARSE_SIDE = 4  # the coarsest level keeps at least this many pixels per side
ALTERNATIONS = 5


def pyramid_levels(height: int, width: int, max_levels: int = MAX_LEVELS) -> int:
    """How many levels (full resolution included) fit an image of this size."""
    levels = 1
    while levels < max_levels and min(height, width) >> levels >= MIN_COARSE_SIDE:
        levels += 1
    return levels


def _pool(image):
    """2x2 average pooling of (..., H, W, C); an odd last row/column is dropped."""
    h, w = image.shape[-3] // 2 * 2, image.shape[-2] // 2 * 2
    image = image[..., :h, :w, :]
    shape = (*image.shape[:-3], h // 2, 2, w // 2, 2, image.shape[-1])
    return image.reshape(shape).mean(axis=(-4, -2))


def _gaussian_matrix(n: int, sigma: float) -> np.ndarray:
    """(n, n) matrix of a 1-D Gaussian blur of size 2*ceil(sigma)+1, zero padded."""
    radius = math.ceil(sigma)
    taps = np.exp(-0.5 * (np.arange(-radius, radius + 1) / sigma) ** 2)
    taps /= taps.sum()
    matrix = np.zeros((n, n))
    for offset, tap in zip(range(-radius, radius + 1), taps, strict=True):
        matrix += tap * np.eye(n, k=offset)
    return matrix.astype(np.float32)


def _blur(image, sigma: float):
    """Separable Gaussian blur of (H, W, C) (small images: the coarsest level)."""
    rows = jnp.asarray(_gaussian_matrix(image.shape[0], sigma))
    cols = jnp.asarray(_gaussian_matrix(image.shape[1], sigma))
    return jnp.einsum("ij,jkc,lk->ilc", rows, image, cols)


def loss_terms(image, levels: int):
    """The images each term compares, most blurred first: a list of arrays."""
    pyramid = [image]
    for _ in range(levels - 1):
        pyramid.append(_pool(pyramid[-1]))
    coarse = pyramid[-1]
    return [_blur(coarse, s) for s in BLUR_SIGMAS] + pyramid[::-1]


def term_count(levels: int) -> int:
    return len(BLUR_SIGMAS) + levels


class MultiscaleLoss:
    """Per-term MSEs of an (H, W, 3) image against a fixed target.

    `terms(image)` is the (n_terms,) vector of MSEs, most blurred first; the last one is the
    plain full-resolution MSE. `__call__(image, weights)` is the weighted sum a stage optimises.
    """

    def __init__(self, target: np.ndarray | jax.Array):
        target = jnp.asarray(target, dtype=jnp.float32)
        if target.ndim == 2:
            target = target[..., None]
        self.shape = tuple(target.shape)
        self.levels = pyramid_levels(self.shape[0], self.shape[1])
        self.n_terms = term_count(self.levels)
        self._targets = loss_terms(target, self.levels)

    def terms(self, image):
        image = jnp.asarray(image, dtype=jnp.float32)
        if image.ndim == 2:
            image = image[..., None]
        return jnp.stack(
            [
                jnp.mean((a - b) ** 2)
                for a, b in zip(loss_terms(image, self.levels), self._targets, strict=True)
            ]
        )

    def __call__(self, image, weights):
        return jnp.dot(self.terms(image), weights)


def stage_weights(stage: int, n_terms: int, only: bool = False) -> np.ndarray:
    """0/1 weights of stage `stage` (0-based): the first stage+1 terms (only that term when
    `only`: the last term alone is the plain full-resolution L2)."""
    weights = np.zeros(n_terms, dtype=np.float32)
    if only:
        weights[stage] = 1.0
    else:
        weights[: stage + 1] = 1.0
    return weights


def stage_length(iters: int, n_terms: int, alternations: int = ALTERNATIONS) -> int:
    """Iterations per stage: the budget spread over `alternations` walks through all stages."""
    return max(1, iters // (alternations * n_terms))
