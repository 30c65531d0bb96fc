"""The smoothing transform and `dx.smooth`: rule-table coverage, options and their errors, the
σ -> 0 limit, both backends, the MC fallback for ops without a rule, and the olympic rings
against a 16 x 16 supersampled ground truth."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import dirax as dx
from dirax.backends import numpy_ref
from dirax.compile import compile_graph
from dirax.dsl.params import ParamRangeWarning
from dirax.errors import SmoothingError
from dirax.ir.ops import Op
from dirax.shaders.olympic_rings import olympic_rings
from dirax.smoothing import constant_rho
from dirax.transforms.smooth import SmoothingFallbackWarning, SmoothOptions, smooth_transform
from dirax.transforms.smooth.rules import NO_RULE, RULE_TABLES, STRUCTURAL


def test_every_op_has_a_rule_in_every_table_or_a_reason():
    for name, table in RULE_TABLES.items():
        covered = set(table) | NO_RULE | STRUCTURAL
        assert covered == set(Op), (name, set(Op) - covered)
        assert not set(table) & STRUCTURAL


@dx.program(params={"c": dx.param(0.3)})
def mixed(x, y, p):
    u = x * 0.21 + y * 0.13
    wave = dx.sin(u) * dx.exp(-0.01 * u) + dx.floor(u) * 0.1 + dx.fract(u * 0.5)
    edge = dx.select((dx.abs(u - 5.0) < 2.0) & (dx.sqrt(u + 1.0) > p.c), wave, dx.cos(u) ** 3)
    return dx.max(edge, dx.min(u * 0.1, 0.5)) + dx.mod(u, 1.7) + dx.log(u + 2.0) / (u + 1.0)


@pytest.mark.parametrize("rule", ["gaussian", "dorn", "none"])
def test_tiny_sigma_reproduces_the_program(rule):
    plain = mixed.render(16, 12, backend="numpy", dtype=np.float64)
    smooth = dx.smooth(mixed, sigma=1e-9, rule=rule).render(
        16, 12, backend="numpy", dtype=np.float64
    )
    np.testing.assert_allclose(smooth, plain, atol=1e-6)


@pytest.mark.parametrize("rule", ["gaussian", "dorn", "none", "mc:4"])
def test_numpy_and_jax_agree(rule):
    aa = dx.smooth(mixed, rule=rule, rho="affine" if rule == "gaussian" else "zero")
    ref = aa.render(16, 12, backend="numpy")  # float32, like the jax backend
    got = aa.render(16, 12, backend="jax")
    assert np.isfinite(ref).all()
    np.testing.assert_allclose(got, ref, atol=2e-4, rtol=1e-4)
    exact = aa.render(16, 12, backend="numpy", dtype=np.float64)
    np.testing.assert_allclose(got, exact, atol=5e-3)  # the affine ρ's differences lose digits


def test_constant_rho_is_measured_over_the_domain():
    @dx.program()
    def pair(x, y, p):
        return x + (x + y)  # corr(x, x + y) over a square domain = 1 / √2

    table = constant_rho(compile_graph(pair), (64, 64), {})
    outer = graph_add(pair)
    inner = next(i for i in table if i != outer)  # x + y: uncorrelated over the square
    assert table[outer] == pytest.approx(1 / np.sqrt(2), abs=1e-3)
    assert table[inner] == pytest.approx(0.0, abs=1e-9)
    options = SmoothOptions(sigma=0.5, rho="constant", with_variance=True, rho_table=table)
    _, var = numpy_ref.evaluate(
        smooth_transform(compile_graph(pair), options), (2, 2), {}, dtype=np.float64
    ).fields
    want = 0.25 + 0.5 + 2 * table[outer] * 0.5 * np.sqrt(0.5)  # Var x + Var(x+y) + 2ρσσ
    np.testing.assert_allclose(var, want, rtol=1e-12)
    img = dx.smooth(pair, rho="constant").render(8, 8, backend="numpy")  # runs the pass itself
    np.testing.assert_allclose(img, dx.smooth(pair).render(8, 8, backend="numpy"), atol=1e-5)


def graph_add(program):
    return compile_graph(program).outputs[0].id


def test_constant_rho_without_a_table_is_an_error():
    with pytest.raises(SmoothingError, match="constant-rho"):
        smooth_transform(compile_graph(mixed), SmoothOptions(rho="constant"))


def test_division_near_zero_is_finite():
    @dx.program()
    def ratio(x, y, p):
        return 1.0 / (x * 0.01 - 0.1) + dx.sqrt(x * 0.02 - 0.1) + dx.tan(y * 0.1)

    img = dx.smooth(ratio, sigma=2.0).render(30, 30, backend="numpy", dtype=np.float64)
    plain = ratio.render(30, 30, backend="numpy", dtype=np.float64)
    defined = np.isfinite(plain)
    assert np.isfinite(img[defined]).all()


def test_sqrt_at_the_edge_of_its_domain_is_finite():
    @dx.program(axes=("x",))
    def disc(x, p):
        u = x * 0.01 - 1.0
        return dx.sqrt(1.0 - u * u)  # E[1 - U²] = 1 - μ² - σ² < 0 just inside |u| = 1

    img = dx.smooth(disc, sigma=3.0).render(shape=(200,), backend="numpy", dtype=np.float64)
    assert np.isfinite(img).all() and img.min() >= 0.0


def test_ops_without_a_rule_fall_back_to_mc_with_a_warning():
    @dx.program()
    def angle(x, y, p):
        return dx.atan2(y - 8.0, x - 8.0)

    with pytest.warns(SmoothingFallbackWarning, match="atan2"):
        aa = dx.smooth(angle)
    img = aa.render(16, 16, backend="numpy")
    assert np.isfinite(img).all()
    assert np.array_equal(img, aa.render(16, 16, backend="numpy"))  # the same seed, same image
    assert not np.array_equal(img, aa.render(16, 16, backend="numpy", seed=1))


def test_rules_per_node_and_per_op():
    graph = compile_graph(mixed)
    floor = next(n for n in graph.nodes if n.op is Op.FLOOR)
    a = dx.smooth(mixed, rules={floor.id: "mc:16"}).render(16, 12, backend="numpy")
    b = dx.smooth(mixed, rules={Op.FLOOR: "none", Op.SIN: "dorn"}).render(16, 12, backend="numpy")
    c = dx.smooth(mixed).render(16, 12, backend="numpy")
    assert np.isfinite(a).all() and np.isfinite(b).all()
    assert np.abs(a - c).max() > 1e-4 and np.abs(b - c).max() > 1e-4


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"sigma": 0.0}, "sigma"),
        ({"sigma": -1.0}, "sigma"),
        ({"sigma": float("nan")}, "sigma"),
        ({"sigma": (0.5,)}, "per axis"),
        ({"rule": "blur"}, "unknown smoothing rule"),
        ({"rule": "mc:7"}, "sample counts"),
        ({"rule": "gaussian:4"}, "only the 'mc' rule"),
        ({"rho": "psychic"}, "rho mode"),
        ({"rules": {10**6: "mc"}}, "has no node"),
        ({"rules": {0: "dorn"}}, "leaf"),
        ({"rules": ["mc"]}, "maps node ids"),
    ],
)
def test_bad_requests_raise_clear_errors(kwargs, message):
    with pytest.raises(SmoothingError, match=message):
        dx.smooth(mixed, **kwargs)


def test_not_a_program():
    with pytest.raises(SmoothingError, match="dirax program"):
        dx.smooth(lambda x, y: x)


def test_registered_in_the_compile_path():
    graph = compile_graph(mixed, "smooth")
    assert graph.name == "mixed.smooth" and graph.record.smoothed


# --- the olympic rings against a 16 x 16 supersampled ground truth -------------------------------
def _ring_params(scale: float) -> dict:
    out = {}
    for p in olympic_rings.params:
        value = np.asarray(p.default) if p.is_vector else p.default[0]
        if p.name.endswith(("_center", "_radius")):
            value = np.asarray(value) * scale
        out[p.name] = value
    return out


def test_smoothed_olympic_rings_are_closer_to_supersampling_than_aliased():
    w, h, ss = 120, 80, 16  # the 960 x 640 logo scaled by 1/8; ground truth at 16x16 per pixel
    small, big = _ring_params(1 / 8), _ring_params(ss / 8)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ParamRangeWarning)  # the scaled centres leave the ranges
        truth = olympic_rings.render(w * ss, h * ss, big).reshape(h, ss, w, ss, 3).mean(axis=(1, 3))
        aliased = olympic_rings.render(w, h, small)
        smooth = dx.smooth(olympic_rings).render(w, h, small)
    assert np.isfinite(smooth).all()
    err_smooth = np.sqrt(np.mean((smooth - truth) ** 2))
    err_aliased = np.sqrt(np.mean((aliased - truth) ** 2))
    assert err_smooth < 0.75 * err_aliased, (err_smooth, err_aliased)  # measured: 0.030 vs 0.051


def test_erf_op_has_a_correct_ad_rule():
    from dirax.dsl.values import unary

    @dx.program(params={"a": dx.param(0.3)})
    def bell(x, y, p):
        return unary(Op.ERF, (x - 4.0) * p.a)

    cot = np.ones((6, 8))
    ad = bell.vjp({"a": 0.3}, cot, method="ad", backend="numpy")["a"]
    fd = bell.vjp({"a": 0.3}, cot, method="fd", backend="numpy")["a"]
    np.testing.assert_allclose(ad, fd, rtol=1e-3)
