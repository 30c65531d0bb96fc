"""Value ranges by interval arithmetic, and the power rule that uses them: a high power of a
value known to lie in [0, hi] takes the moments of a Beta distribution with the value's mean
and variance, so its smoothed mean stays within [0, hi^p] where the Gaussian moment explodes,
and equals the Gaussian answer for narrow kernels."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import dirax as dx
from dirax.backends import numpy_ref
from dirax.compile import compile_graph
from dirax.ir.ops import Op
from dirax.transforms.smooth import SmoothOptions, smooth_transform
from dirax.transforms.smooth.ranges import EVERYTHING, value_ranges

from .helpers import gauss_expect


@dx.program(params={"k": dx.param(1.0)})
def shapes(x, y, p):
    c = dx.clamp(dx.sin(x) * 2.0 + y, 0.0, 1.0)
    return dx.vec4(c**50, dx.fract(x) * 3.0 - 1.0, dx.select(x > y, dx.cos(y), 4.0), x * p.k)


def test_intervals_of_a_small_program():
    graph = compile_graph(shapes)
    ranges = value_ranges(graph)
    out = [ranges[o.id] for o in graph.outputs]
    assert out[0] == (0.0, 1.0)
    assert out[1] == (-1.0, 2.0)
    assert out[2] == (-1.0, 4.0)
    assert out[3] == EVERYTHING
    (sin,) = [n for n in graph.nodes if n.op is Op.SIN]
    assert ranges[sin.id] == (-1.0, 1.0)


@dx.program(params={"m": dx.param(0.5), "s": dx.param(0.1)})
def highlight(x, y, p):
    # u ~ N(m, s²) along x when smoothed with σ = 1 (x is centred on the sample)
    u = p.m + (x - 8.5) * p.s
    return dx.clamp(u, 0.0, 1.0) ** 50


def smoothed_mean(m: float, s: float) -> float:
    graph = smooth_transform(compile_graph(highlight), SmoothOptions(sigma=(1.0, 1e-9)))
    values = {"m": np.array([m]), "s": np.array([s])}
    out = numpy_ref.evaluate(graph, (17, 1), values, dtype=np.float64)
    return float(np.asarray(out.fields[0])[0, 8])


@pytest.mark.parametrize("m", [0.2, 0.6, 0.95, 1.1])
@pytest.mark.parametrize("s", [0.05, 0.2, 0.5, 2.0])
def test_high_power_of_a_clamped_value_stays_in_its_range(m, s):
    """The Beta moments on [0, 1] with the clamped value's mean and variance (Clark)."""
    mean = smoothed_mean(m, s)
    assert 0.0 <= mean <= 1.0
    truth = gauss_expect(lambda u: np.clip(u, 0.0, 1.0) ** 50, m, s)
    # two moments cannot say how much mass the clamp piled up at 1 (measured: at most 0.15
    # off on this grid, where the Gaussian moment of the same statistics is off by up to 1e7)
    assert abs(mean - truth) < 0.16, (mean, truth)


def test_narrow_kernels_keep_the_gaussian_answer():
    for m in (0.5, 0.9):
        truth = gauss_expect(lambda u: np.clip(u, 0.0, 1.0) ** 50, m, 0.002)
        assert math.isclose(smoothed_mean(m, 0.002), truth, rel_tol=2e-3)


@pytest.mark.parametrize(("hi", "power"), [(3.0, 50), (100.0, 80)])
def test_high_powers_of_a_wide_range_stay_finite_in_float32(hi, power):
    """hi^(2p) is past float32 (3^100) or even float64 (100^160): the Beta moments carry hi per
    group of factors and are capped, and means are kept inside the node's range, so no NaN, no
    OverflowError and no value outside [0, 1], on both backends. (Not accurate: past u = 1 the
    power is heavy-tailed and the Gaussian clamp rule gives ~0 instead of ~1.)"""

    @dx.program(params={"k": dx.param(0.05)})
    def steep(x, y, p):
        return dx.clamp(dx.clamp(x * p.k, 0.0, hi) ** power, 0.0, 1.0)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        smoothed = dx.smooth(steep)
        for backend in ("numpy", "jax"):
            image = np.asarray(smoothed.render(34, 2, backend=backend, dtype=np.float32))
            assert np.isfinite(image).all() and image.min() >= 0.0 and image.max() <= 1.0
            assert image[0, 0] < 1e-3  # dark at u = 0
