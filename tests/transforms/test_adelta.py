"""Aδ: the worked examples of §2.4.2, the half-kernel and axis-choice tests, and its reduction
to AD on continuous programs (spec ch2-3 §2.11, §13 T1, T4, T5, T6)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

import dirax as dx
from dirax.compile import compile_graph
from dirax.dsl.values import unary
from dirax.ir import verify
from dirax.ir.ops import Op
from dirax.transforms.adelta import AdeltaOptions, adelta_transform
from tests.transforms.test_ad import SHAPE, make_program, recipes

N = 12  # samples of the 1D programs; the jump sits between samples 4 and 5


def one_d(body, theta=0.3):
    """A 1D program over x with parameter t (theta); g = x - 5 + t crosses 0 near x = 4.7."""

    @dx.program(params={"t": dx.param(theta)}, axes=("x",))
    def prog(x, p):
        return body(x - 5.0 + p.t, x, p.t)

    return prog


def H(g):  # noqa: N802 - the Heaviside step of the dissertation, H(0) = 1
    return dx.select(g >= 0.0, 1.0, 0.0)


def erf(v):  # no DSL function: erf enters programs through the smoothing transform
    return unary(Op.ERF, v)


def row(program, method="adelta", name="t"):
    gmap = program.gradient_map(
        {}, name, shape=(N,), method=method, backend="numpy", assignment="average"
    )
    total = program.vjp({}, np.ones(N), method=method, backend="numpy", dtype="float64")[name]
    return gmap, float(total)


# f, expected row sum of d f / d t (the derivative of the integral of f over the row)
WORKED = [
    ("H", lambda g, x, t: H(g), 1.0),
    ("H*H shared", lambda g, x, t: H(g) * H(g), 1.0),
    ("H^2", lambda g, x, t: H(g) ** 2, 1.0),
    ("3H+2", lambda g, x, t: 3.0 * H(g) + 2.0, 3.0),
    ("select 5/2", lambda g, x, t: dx.select(g >= 0.0, 5.0, 2.0), 3.0),
    ("nested flip", lambda g, x, t: H(2.0 * H(g) - 1.5), 1.0),
    ("nested no flip", lambda g, x, t: H(2.0 * H(g) - 2.5), 0.0),
    ("(2+3H)*H", lambda g, x, t: (2.0 + 3.0 * H(g)) * H(g), 5.0),
    # h(H(g)) jumps by h(1) - h(0): the secant, not h'(H) times the jump of H
    ("erf(H)", lambda g, x, t: erf(H(g)), math.erf(1.0)),
    ("erf(2H-0.5)", lambda g, x, t: erf(2.0 * H(g) - 0.5), math.erf(1.5) - math.erf(-0.5)),
]


@pytest.mark.parametrize("name, body, want", WORKED, ids=[w[0] for w in WORKED])
def test_worked_examples_on_the_grid(name, body, want):
    program = one_d(body)
    gmap, total = row(program)
    assert total == pytest.approx(want, abs=1e-12)
    # both samples next to the jump (x = 4.5 and 5.5, g = -0.2 and 0.8) get half each
    expected = np.zeros(N)
    expected[4] = expected[5] = want / 2
    np.testing.assert_allclose(gmap, expected, atol=1e-12)
    ad_map, ad_total = row(program, "ad")
    assert ad_total == 0.0 and not ad_map.any()  # plain AD misses the jump


def test_relu_gets_the_covered_length():
    """(x + t) H(x + t), an e_c program: d/dt of its integral over [0, 12] is the length 7.3
    where x + t > 0. Aδ gets it exactly; AD counts the 7 samples with g > 0."""
    program = one_d(lambda g, x, t: g * H(g))
    gmap, total = row(program)
    assert total == pytest.approx(7.3, abs=1e-9)
    np.testing.assert_allclose(gmap[3:7], [0.0, 0.4, 0.9, 1.0], atol=1e-6)
    _, ad = row(program, "ad")
    assert ad == 7.0


def test_one_pixel_bar_uses_both_half_kernels():
    """T4: a bar one sample wide; a single U[-1, 1] kernel would give 0.25 (or 0)."""

    @dx.program(params={"a": dx.param(5.0), "b": dx.param(6.0)}, axes=("x",))
    def bar(x, p):
        return dx.select((x >= p.a) & (x <= p.b), 1.0, 0.0)

    gmap = bar.gradient_map({}, "b", shape=(N,), backend="numpy", assignment="average")
    expected = np.zeros(N)
    expected[5] = expected[6] = 0.5
    np.testing.assert_allclose(gmap, expected, atol=1e-12)
    gmap_a = bar.gradient_map({}, "a", shape=(N,), backend="numpy", assignment="average")
    expected[:] = 0
    expected[4] = expected[5] = -0.5
    np.testing.assert_allclose(gmap_a, expected, atol=1e-12)


def test_horizontal_edge_needs_the_y_axis():
    """T6: H(y - t) has no jump along x; the combined estimator finds it along y."""

    @dx.program(params={"t": dx.param(7.3), "c": dx.param(0.6)})
    def edge(x, y, p):
        return dx.select(y - p.t >= 0.0, p.c, 0.0)

    w, h = 9, 14
    total = edge.vjp({}, np.ones((h, w)), method="adelta", backend="numpy", dtype="float64")["t"]
    assert float(total) == pytest.approx(-w * 0.6, rel=1e-12)
    x_only = adelta_transform(edge.graph, AdeltaOptions(axes=(0,)))
    from dirax.backends import numpy_ref

    values = {"t": np.array([7.3]), "c": np.array([0.6])}
    sums = numpy_ref.evaluate(x_only, (w, h), values, {"cot:0": np.ones((h, w))}).sums
    assert float(sums[0]) == 0.0


def test_diagonal_edge_is_counted_once():
    """A 45-degree edge flips along both axes; the per-pixel axis choice keeps one of them."""

    @dx.program(params={"t": dx.param(10.25)})
    def diag(x, y, p):
        return dx.select(x + y - p.t >= 0.0, 1.0, 0.0)

    w = h = 16
    total = diag.vjp({}, np.ones((h, w)), method="adelta", backend="numpy")["t"]
    # moving the edge by dt moves it by dt / sqrt(2) perpendicular along a length of ~ sqrt(2) t
    exact = -(10.25 - 0.0)  # d/dt of the count of samples with x + y >= t, for t well inside
    assert float(total) == pytest.approx(exact, rel=0.08)


def test_two_discontinuities_in_one_half_kernel_are_nullified():
    """Two independent edges flip between the same pair of samples: that half contributes 0."""

    @dx.program(params={"a": dx.param(4.8), "b": dx.param(4.9)}, axes=("x",))
    def two(x, p):
        return dx.select(x >= p.a, 1.0, 0.0) + dx.select(x >= p.b, 2.0, 0.0)

    gmap = two.gradient_map({}, "a", shape=(N,), backend="numpy", assignment="average")
    assert not gmap.any()
    off = adelta_transform(two.graph, AdeltaOptions(nullify=False))
    assert off is not None  # without nullification the same half does contribute
    from dirax.backends import numpy_ref

    values = {"a": np.array([4.8]), "b": np.array([4.9])}
    sums = numpy_ref.evaluate(off, (N,), values, {"cot:0": np.ones(N)}).sums
    assert float(sums[0]) != 0.0


def test_no_dirac_term_when_the_boolean_does_not_flip():
    """Clause x >= a flips, but the OR stays true because of the other clause: no jump."""

    @dx.program(params={"a": dx.param(4.7)}, axes=("x",))
    def cover(x, p):
        return dx.select((x >= p.a) | (x >= 0.0), 1.0, 0.0)

    _, total = row(cover, name="a")
    assert total == 0.0


def test_negated_clause_has_the_right_sign():
    @dx.program(params={"a": dx.param(4.7)}, axes=("x",))
    def below(x, p):
        return dx.select(~(x >= p.a), 1.0, 0.0)  # 1 left of a: grows with a

    _, total = row(below, name="a")
    assert total == pytest.approx(1.0, abs=1e-12)


def test_tiny_jumps_never_give_nan_or_inf():
    """A guarded division: g barely changes between samples yet flips; the gradient is finite."""

    @dx.program(params={"t": dx.param(-4.5e-9)})
    def flat(x, y, p):
        return dx.select(x * 1e-9 + p.t >= 0.0, 1.0, 0.0) + dx.sin(p.t + p.t * (x > 3.0))

    g = flat.vjp({}, np.ones((4, 8)), method="adelta", backend="numpy", dtype="float64")
    assert np.isfinite(g["t"])


def test_part_dependency_falls_back_to_ad():
    """sin(t + t H(x - 3)): the secant's denominator is 0 away from x = 3; the rule uses h'."""

    @dx.program(params={"t": dx.param(0.4)}, axes=("x",))
    def part(x, p):
        return dx.sin(p.t + p.t * H(x - 3.0))

    ad = part.gradient_map({}, "t", shape=(N,), method="ad", backend="numpy")
    ours = part.gradient_map({}, "t", shape=(N,), backend="numpy")
    assert np.all(np.isfinite(ours))
    np.testing.assert_allclose(ours, ad, atol=1e-12)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(recipe=recipes)
def test_adelta_equals_ad_exactly_on_continuous_programs(recipe):
    program = make_program(recipe)
    graph = compile_graph(program, "adelta")
    verify(graph)
    cot = np.random.default_rng(1).normal(size=(SHAPE[1], SHAPE[0], 2))
    ours = program.vjp({}, cot, method="adelta", backend="numpy")
    ad = program.vjp({}, cot, method="ad", backend="numpy")
    for k in ours:
        np.testing.assert_array_equal(ours[k], ad[k])


def test_adelta_graph_is_verified_and_non_dirac_params_are_plain_ad():
    from dirax.shaders import circle

    graph = compile_graph(circle, "adelta")
    assert verify(graph) is graph
    assert set(graph.record.gradient.dirac) == {("cx", 0), ("cy", 0), ("r", 0)}
    cot = np.random.default_rng(0).normal(size=(32, 32, 3))
    params = {"cx": 16.2, "cy": 15.7, "r": 9.3}
    ours = circle.vjp(params, cot, method="adelta", backend="numpy")
    ad = circle.vjp(params, cot, method="ad", backend="numpy")
    np.testing.assert_allclose(ours["color"], ad["color"], rtol=1e-6)


def test_jax_function_with_adelta_composes_with_grad():
    import jax
    import jax.numpy as jnp

    from dirax.shaders import circle

    f = dx.jax_function(circle, 48, 48, method="adelta")
    target = jnp.asarray(circle.render(48, 48, {"cx": 24.0, "cy": 24.0, "r": 12.0}))

    def loss(p):
        return jnp.sum((f(p) - target) ** 2)

    g = jax.grad(loss)({"cx": 22.0, "cy": 24.0, "r": 12.0})
    assert float(g["cx"]) < 0  # moving right, towards the target, lowers the loss
    assert abs(float(g["cy"])) < abs(float(g["cx"])) / 4
    program_g = circle.vjp(
        {"cx": 22.0, "cy": 24.0, "r": 12.0},
        2 * (np.asarray(f({"cx": 22.0, "cy": 24.0, "r": 12.0})) - np.asarray(target)),
        method="adelta",
    )
    assert float(g["cx"]) == pytest.approx(float(program_g["cx"]), rel=1e-4)
