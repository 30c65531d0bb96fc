"""On-the-fly data of dirax.learn: jittered 1-SPP inputs, supersampled targets, seeded."""

from __future__ import annotations

import numpy as np
import pytest

from dirax.learn.data import TileSource
from dirax.learn.layout import program_layout
from dirax.learn.network import MARGIN
from dirax.learn.sampling import JitteredRenderer
from dirax.shaders import mandelbrot

SIZE = 8


@pytest.fixture(scope="module")
def source():
    return TileSource(mandelbrot, program_layout(mandelbrot), SIZE, spp=4, seed=3)


def test_zero_jitter_is_the_plain_render():
    renderer = JitteredRenderer(mandelbrot.graph, 16, 12)
    from dirax.learn.sampling import Camera

    camera = Camera({"cx": [-0.7], "cy": [0.1], "zoom": [0.5], "time": [2.0]}, (0.0, 0.0))
    got = renderer.render([camera], np.zeros((1, 12, 16, 2)))[0]
    want = mandelbrot.render(16, 12, params={"cx": -0.7, "cy": 0.1, "zoom": 0.5, "time": 2.0})
    assert np.allclose(got, want, atol=1e-5)


def test_same_seed_same_batch(source):
    split = source.split(3, 0)
    again = TileSource(mandelbrot, source.layout, SIZE, spp=4, seed=3)
    split2 = again.split(3, 0)
    assert np.array_equal(split.reference, split2.reference)
    a, b = source.batch(split, 7, 2), again.batch(split2, 7, 2)
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x, y)


def test_inputs_are_drawn_again_every_step_targets_stay(source):
    split = source.split(2, 0)
    raw1, jitter1, _ = source.batch(split, 1, 2)
    raw2, jitter2, _ = source.batch(split, 2, 2)
    assert raw1.shape == (2, SIZE + 2 * MARGIN, SIZE + 2 * MARGIN, 3)
    assert not np.array_equal(jitter1, jitter2)
    assert 0.2 < np.std(jitter1) < 0.4  # σ = 0.3 px


def test_other_seed_other_cameras(source):
    other = TileSource(mandelbrot, source.layout, SIZE, spp=4, seed=4)
    assert not np.array_equal(source.split(2, 0).reference, other.split(2, 0).reference)


def test_reference_is_closer_to_the_truth_than_one_sample(source):
    split = source.split(2, 5)
    raw, _ = source.fixed_inputs(split, 0)
    noisy = raw[:, MARGIN:-MARGIN, MARGIN:-MARGIN]
    many = source.colour.supersampled(split.cameras, 16, np.random.default_rng(9))
    assert np.mean((split.reference - many) ** 2) < np.mean((noisy - many) ** 2)
