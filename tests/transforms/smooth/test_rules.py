"""The rule families against sampling and quadrature: binary moments (spec T3), exactness
classes (T4), the σ⁴ order of accuracy (T5), the 1D figures of §5.7 (T8) and the MC rule (T9)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import dirax as dx
from dirax.backends import numpy_ref
from dirax.compile import compile_graph
from dirax.ir.ops import Op
from dirax.ir.semantics import hash_uniform
from dirax.transforms.smooth import SmoothOptions, smooth_transform
from dirax.transforms.smooth.context import Stat
from dirax.transforms.smooth.mc import MC_STREAM_BASE, mc_groups
from dirax.transforms.smooth.rules import _mod, _sum_stat, product_stat
from tests.transforms.smooth.helpers import box_quad, eval_nodes, gauss_expect


def smoothed(program, shape, **options):
    graph = smooth_transform(compile_graph(program), SmoothOptions(**options))
    return numpy_ref.evaluate(graph, shape, {}, dtype=np.float64).fields


# --- T3: Eq. 5.10 (corrected) against 10^6 samples of a bivariate normal -------------------------
@pytest.mark.parametrize("rho", [-0.9, 0.0, 0.5, 1.0])
def test_binary_moments_match_sampling(rho):
    rng = np.random.default_rng(1)
    ma, sa, mb, sb = 0.7, 0.9, -1.3, 0.6
    n = 10**6
    z1, z2 = rng.standard_normal(n), rng.standard_normal(n)
    a = ma + sa * z1
    b = mb + sb * (rho * z1 + math.sqrt(1 - rho**2) * z2)

    def build(c, ma_, va_, mb_, vb_):
        A, B, r = Stat(ma_, va_), Stat(mb_, vb_), c.const(rho)
        out = []
        for s in (
            _sum_stat(c, A, B, r, 1.0),
            _sum_stat(c, A, B, r, -1.0),
            product_stat(c, A, B, r),
        ):
            out += [s.mean, s.var]
        return out

    got = eval_nodes(build, ma=[ma], va=[sa**2], mb=[mb], vb=[sb**2])
    for k, y in enumerate((a + b, a - b, a * b)):
        mean, var = got[2 * k][0], got[2 * k + 1][0]
        se_mean = y.std() / math.sqrt(n)
        se_var = ((y - y.mean()) ** 2).std() / math.sqrt(n)
        assert abs(mean - y.mean()) <= 5 * se_mean
        assert abs(var - y.var()) <= 5 * se_var


def test_mod_by_a_constant_matches_quadrature():
    ma, sa, b = 2.3, 0.7, 1.5  # support 2√3 σ_a / b >= T2: no fract truncation

    def build(c, ma_, va_):
        s = _mod(c, None, [Stat(ma_, va_), Stat(c.const(b), c.const(0.0))], "zero")
        return [s.mean, s.var]

    mean, var = (v[0] for v in eval_nodes(build, ma=[ma], va=[sa**2]))
    h = math.sqrt(3) * sa
    pts = [b * k for k in range(-2, 6)]
    f = lambda u: b * ((u / b) - math.floor(u / b))  # noqa: E731
    want_m = box_quad(f, ma, h, pts)
    want_2 = box_quad(lambda u: f(u) ** 2, ma, h, pts)
    assert mean == pytest.approx(want_m, abs=1e-6)
    assert var == pytest.approx(want_2 - want_m**2, abs=1e-6)


# --- T4: exactness classes -----------------------------------------------------------------------
SIG = (0.3, 0.7, 0.45)
SHAPE3 = (3, 2, 2)


def _coords():
    x, y, z = np.meshgrid(*(np.arange(n) + 0.5 for n in SHAPE3), indexing="ij")
    return x.T, y.T, z.T  # arrays are laid out last axis first


@dx.program(axes=("x", "y", "z"))
def exact_ag(x, y, z, p):
    return ((2.0 * x + y) ** 2 + dx.cos(y - 2.0 * x)) * z**2


@dx.program(axes=("x", "y", "z"))
def exact_dorn(x, y, z, p):
    return ((2.0 * x) ** 2 + dx.cos(y)) * z**2


def test_adaptive_gaussian_is_exact_on_its_class():
    (got,) = smoothed(exact_ag, SHAPE3, sigma=SIG)
    x, y, z = _coords()
    sx, sy, sz = SIG
    want = (
        (2 * x + y) ** 2 + 4 * sx**2 + sy**2 + np.cos(y - 2 * x) * np.exp(-(sy**2 + 4 * sx**2) / 2)
    )
    want = want * (z**2 + sz**2)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)


def test_improved_dorn_is_exact_on_its_class():
    (got,) = smoothed(exact_dorn, SHAPE3, sigma=SIG, rule="dorn")
    x, y, z = _coords()
    sx, sy, sz = SIG
    want = (4 * x**2 + 4 * sx**2 + np.cos(y) * np.exp(-(sy**2) / 2)) * (z**2 + sz**2)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)


@dx.program(axes=("x",))
def x_minus_x(x, p):
    return x - x


@dx.program(axes=("x", "y"))
def affine_pair(x, y, p):
    return (2.0 * x + 3.0 * y) + (x - y)


def test_dorn_variance_flaw_and_affine_rho():
    sigma = 0.5
    _, var_dorn = smoothed(x_minus_x, (3,), sigma=sigma, rule="dorn", with_variance=True)
    np.testing.assert_allclose(var_dorn, (2 * sigma) ** 2)  # the documented flaw
    _, var_ag = smoothed(x_minus_x, (3,), sigma=sigma, rho="affine", with_variance=True)
    np.testing.assert_allclose(var_ag, 0.0, atol=1e-12)
    _, var = smoothed(affine_pair, (3, 2), sigma=sigma, rho="affine", with_variance=True)
    np.testing.assert_allclose(var, 13 * sigma**2, rtol=1e-12)  # 3x + 2y
    _, var0 = smoothed(affine_pair, (3, 2), sigma=sigma, rho="zero", with_variance=True)
    np.testing.assert_allclose(var0, 15 * sigma**2, rtol=1e-12)  # ρ = 0 misses the -2σ²


# --- T5: error O(σ⁴) for compositions (Eq. 5.17) -------------------------------------------------
@dx.program(axes=("x",))
def sin_sq_at_one(x, p):
    return dx.sin((x + 0.5) ** 2)  # x = 0.5 at the first sample: sin(u²) at u = 1


def test_order_of_accuracy_is_sigma_to_the_fourth():
    sigmas = [0.01, 0.02, 0.04, 0.08]
    errs = []
    for s in sigmas:
        (got,) = smoothed(sin_sq_at_one, (1,), sigma=s)
        errs.append(abs(got[0] - gauss_expect(lambda u: np.sin(u**2), 1.0, s)))
    slope = np.polyfit(np.log(sigmas), np.log(errs), 1)[0]
    assert 3.7 <= slope <= 4.3, (errs, slope)
    assert errs[0] == pytest.approx(2.16e-8, rel=0.05)


# --- T8: the 1D figures --------------------------------------------------------------------------
SCALE = 0.01  # u = 0.01 x - 4 over 801 samples: u in [-4, 4]; σ_x = 25 gives σ_u = 0.25


@dx.program(axes=("x",))
def fig53(x, p):
    u = x * SCALE - 4.005
    return dx.sin(u * u)


@dx.program(axes=("x",))
def fig54(x, p):
    u = x * (2.5 * SCALE) - (10.0 + 2.5 * SCALE * 0.5)  # u in [-10, 10]
    return dx.sin(u * u) + u * u / 100.0


def _truth(f, us, s):
    return np.array([gauss_expect(f, u, s) for u in us])


def test_figure_5_3_adaptive_gaussian_beats_dorn():
    us = np.arange(801) * SCALE - 4.0
    truth = _truth(lambda u: np.sin(u**2), us, 0.25)
    (ag,) = smoothed(fig53, (801,), sigma=25.0)
    (dorn,) = smoothed(fig53, (801,), sigma=25.0, rule="dorn")
    (mc,) = smoothed(fig53, (801,), sigma=25.0, rule="mc:8")
    rms = lambda e, m=slice(None): float(np.sqrt(np.mean(e[m] ** 2)))  # noqa: E731
    ag_err, dorn_err = ag - truth, dorn - truth
    assert np.abs(ag_err).max() <= 0.06  # spec: ≈ 0.045
    assert rms(dorn_err) >= 5 * rms(ag_err)  # spec: 0.33 vs 0.023
    assert rms(dorn_err, np.abs(us) > 3) >= 5 * rms(dorn_err, np.abs(us) < 1)
    assert 0.1 <= rms(mc - truth) <= 0.3  # spec: MC(8) ≈ 0.18


def _taylor_smoothing(us, sigma, terms=10):
    """Eq. 5.15 truncated: Σ_k (σ²/2)^k / k! f^(2k) for f = sin(u²) + u²/100. The derivatives of
    e^(iu²) are P_n(u) e^(iu²) with P_(n+1) = P_n' + 2iu P_n."""
    poly = np.polynomial.Polynomial([1.0 + 0j])
    total = np.zeros_like(us)
    for n in range(2 * terms):
        if n % 2 == 0:
            k = n // 2
            deriv = np.imag(poly(us) * np.exp(1j * us**2))
            deriv = deriv + {0: us**2 / 100, 2: 1 / 50}.get(n, 0.0)
            total = total + (sigma**2 / 2) ** k / math.factorial(k) * deriv
        poly = poly.deriv() + np.polynomial.Polynomial([0, 2j]) * poly
    return total


def test_figure_5_4_adaptive_gaussian_stays_close_where_taylor_blows_up():
    us = np.arange(801) * 2.5 * SCALE - 10.0
    truth = _truth(lambda u: np.sin(u**2) + u**2 / 100, us, 0.25)
    (ag,) = smoothed(fig54, (801,), sigma=25.0 / 2.5)
    assert np.abs(ag - truth).max() <= 0.06  # measured: 0.045
    assert np.abs(ag - us**2 / 100).max() <= 1.0
    taylor = _taylor_smoothing(us, 0.25)
    assert np.abs(taylor - truth).max() > 1e3  # spec: ≈ 1.2e4, it amplifies instead of smoothing


# --- T9: the Monte Carlo rule --------------------------------------------------------------------
@dx.program(axes=("x",))
def wavy(x, p):
    return dx.select(dx.fract(x * 0.37) < 0.4, dx.sin(x), x * 0.1)


def test_whole_program_mc_is_jittered_supersampling():
    n, sigma, seed, size = 8, 0.5, 3, 50
    graph = smooth_transform(compile_graph(wavy), SmoothOptions(sigma=sigma, rule="mc", samples=n))
    (got,) = numpy_ref.evaluate(graph, (size,), {}, seed=seed, dtype=np.float64).fields
    index = np.arange(size, dtype=np.uint32)
    total = np.zeros(size)
    for i in range(n):
        u1 = hash_uniform(np, [index], MC_STREAM_BASE + 2 * i, seed).astype(np.float64)
        u2 = hash_uniform(np, [index], MC_STREAM_BASE + 2 * i + 1, seed).astype(np.float64)
        x = index + 0.5 + sigma * np.sqrt(-2 * np.log(1 - u1)) * np.cos(2 * np.pi * u2)
        total += np.where(x * 0.37 - np.floor(x * 0.37) < 0.4, np.sin(x), x * 0.1)
    np.testing.assert_allclose(got, total / n, rtol=1e-12, atol=1e-12)


def test_mc_groups_are_the_largest_connected_mc_subgraphs():
    @dx.program(axes=("x",))
    def chain(x, p):
        a = dx.sin(x)  # MC
        b = dx.exp(a * 0.1)  # gaussian: splits the chain
        return dx.cos(b) + dx.sin(a * 2.0)  # MC, connected to `a` through sin(a * 2)

    graph = compile_graph(chain)
    by_op = {n.op: n for n in graph.nodes}
    exp_node = by_op[Op.EXP]
    marked = {n.id for n in graph.nodes if n.src and n is not exp_node}
    groups = mc_groups(graph.nodes, lambda n: n.id in marked)
    assert set(groups) == marked
    assert len(set(groups.values())) == 1  # one component, joined through `a`, rooted at the add
    assert set(groups.values()) == {graph.outputs[0].id}
    marked.discard(next(n.id for n in graph.nodes if n.op is Op.ADD))
    split = mc_groups(graph.nodes, lambda n: n.id in marked)
    assert len(set(split.values())) == 2  # without the add, cos(b) is on its own


@dx.program(axes=("x",))
def periodic(x, p):
    return dx.sin(x * (2.0 * math.pi))  # every pixel centre sees the same distribution


@pytest.mark.parametrize("n", [16, 32])
def test_mc_error_matches_sigma_over_root_n(n):
    (got,) = smoothed(periodic, (2000,), sigma=0.5, rule=f"mc:{n}")
    sigma_y = math.sqrt(0.5 - 0.5 * math.exp(-8 * math.pi**2 * 0.25))
    assert np.std(got) == pytest.approx(sigma_y / math.sqrt(n), rel=0.2)
    assert abs(np.mean(got)) < 4 * sigma_y / math.sqrt(n * 2000)
