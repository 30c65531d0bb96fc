"""The exact Gaussian rows of floor, fract and mod (`floor_kernels`, rule "convolve") against
quadrature of the true convolution: the kernels over both regimes (erf sum, Fourier series), and
whole programs (a sawtooth, a staircase, a mod ramp) smoothed at σ = 0.5 ... 4 px."""

from __future__ import annotations

import math

import numpy as np
import pytest

import dirax as dx
from dirax.compile import compile_graph
from dirax.ir.ops import Op
from dirax.transforms.smooth import floor_kernels as G
from dirax.tune.variants import Gene, Space, repair
from tests.transforms.smooth.helpers import eval_nodes, gauss_quad

SIGMAS_PX = (0.5, 1.0, 2.0, 3.0, 4.0)


def fract(u: float) -> float:
    return u - math.floor(u)


def _convolution(f, mu: float, sigma: float, period: float = 1.0) -> tuple[float, float]:
    """(E[f(X)], Var f(X)) for X ~ N(mu, sigma²), f with jumps at the multiples of `period`
    (quadrature between the jumps within 9 σ, where the density is not negligible)."""
    first, last = math.floor((mu - 9 * sigma) / period), math.ceil((mu + 9 * sigma) / period)
    jumps = [period * k for k in range(first, last + 1)]
    mean = gauss_quad(f, mu, sigma, jumps)
    return mean, gauss_quad(lambda u: f(u) ** 2, mu, sigma, jumps) - mean**2


@pytest.mark.parametrize("name", ["floor", "fract"])
def test_kernels_match_quadrature_in_both_regimes(name):
    kernel, f = (G.g_floor, math.floor) if name == "floor" else (G.g_fract, fract)
    sigmas = [0.02, 0.1, 0.2, 0.29, 0.3, 0.31, 0.6, 1.5, 3.0]  # SPLIT = 0.3 between
    x, s = (a.ravel() for a in np.meshgrid(np.linspace(-2.7, 3.2, 13), sigmas))
    mean, var = eval_nodes(kernel, x=x, v=s * s)
    want = np.array([_convolution(f, xi, si) for xi, si in zip(x, s, strict=True)])
    np.testing.assert_allclose(mean, want[:, 0], atol=1e-6)
    np.testing.assert_allclose(var, want[:, 1], atol=1e-6)


def test_sigma_zero_gives_the_plain_values():
    x = np.array([-1.5, -0.25, 0.0, 0.7, 3.0])
    for kernel, f in ((G.g_floor, np.floor), (G.g_fract, lambda u: u - np.floor(u))):
        mean, var = eval_nodes(kernel, x=x, v=np.zeros_like(x))
        np.testing.assert_array_equal(mean, f(x))
        np.testing.assert_array_equal(var, 0.0)


@dx.program()
def sawtooth(x, y, p):
    return dx.fract(x / 16.0)


@dx.program()
def staircase(x, y, p):
    return dx.floor(x / 4.0)


@dx.program()
def mod_ramp(x, y, p):
    return dx.mod(x, 16.0) / 16.0


@dx.program()
def stripes(x, y, p):
    wide = dx.select(dx.fract(x / 16.0) >= 0.5, 0.9, 0.1)
    return wide + dx.select(dx.fract(x / 6.0) < 0.3, 0.1, 0.0)


def stripes_of(u: float) -> float:
    return (0.9 if fract(u / 16.0) >= 0.5 else 0.1) + (0.1 if fract(u / 6.0) < 0.3 else 0.0)


# program -> the function of the pixel coordinate x it computes, and its period
PROGRAMS = {
    "sawtooth": (sawtooth, lambda u: fract(u / 16.0), 16.0),
    "staircase": (staircase, lambda u: math.floor(u / 4.0), 4.0),
    "mod": (mod_ramp, lambda u: fract(u / 16.0), 16.0),
    "stripes": (stripes, stripes_of, 0.3),  # (jumps at multiples of 0.3 px are a superset)
}


@pytest.mark.parametrize("name", sorted(PROGRAMS))
def test_smoothed_programs_match_the_true_convolution(name):
    program, f, period = PROGRAMS[name]
    centres = np.arange(48) + 0.5  # three periods of the sawtooth, twelve steps
    for sigma in SIGMAS_PX:
        got = dx.smooth(program, sigma=sigma, rule="convolve").render(
            48, 1, backend="numpy", dtype=np.float64
        )[0]
        want = [_convolution(f, c, sigma, period)[0] for c in centres]
        err = np.abs(got - want).max()
        assert err <= 0.01, f"{name} at sigma {sigma} px: max error {err:.4f}"


def _threshold_quad(c: float, mu: float, sigma: float) -> float:
    ks = range(math.floor(mu - 9 * sigma), math.ceil(mu + 9 * sigma) + 1)
    jumps = [k + d for k in ks for d in (0.0, c)]
    return gauss_quad(lambda u: float(fract(u) < c), mu, sigma, jumps)


@pytest.mark.parametrize("c", [0.25, 0.5, 0.8])
def test_fract_thresholds_match_quadrature(c):
    x, s = (a.ravel() for a in np.meshgrid(np.linspace(-2.7, 3.2, 13), [0.05, 0.2, 0.4, 1.5]))
    (p,) = eval_nodes(lambda ctx, m, v: G.g_fract_below(ctx, m, v, c), x=x, v=s * s)
    want = [_threshold_quad(c, m, w) for m, w in zip(x, s, strict=True)]
    np.testing.assert_allclose(p, want, atol=1e-6)


def test_convolve_jax_agrees_with_numpy():
    aa = dx.smooth(sawtooth, sigma=1.0, rule="convolve")
    np.testing.assert_allclose(
        aa.render(48, 2, backend="jax"), aa.render(48, 2, backend="numpy"), atol=2e-5
    )


def test_the_search_keeps_convolve_only_where_it_differs():
    @dx.program()
    def both(x, y, p):
        return dx.fract(x * 0.1) + dx.sin(x * 0.3) * y

    space = Space(compile_graph(both))
    variant = repair(space, space.uniform(Gene("convolve")))
    for node, gene in zip(space.nodes, variant, strict=True):
        assert gene.rule == ("convolve" if node.op is Op.FRACT else "gaussian")
    tiled = Space(compile_graph(stripes))  # fract(v) >= c takes it too, other selects do not
    variant = repair(tiled, tiled.uniform(Gene("convolve")))
    kept = {n.op for n, g in zip(tiled.nodes, variant, strict=True) if g.rule == "convolve"}
    assert kept == {Op.FRACT, Op.GE, Op.LT}
