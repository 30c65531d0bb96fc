"""Classic reverse-mode AD: against jax.grad of the JAX lowering and against finite differences.

Random continuous programs come from hypothesis: a recipe of total (NaN-free) operations over
the axes and the parameters, so both references are well defined everywhere.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import dirax as dx
from dirax.backends import jax as jax_backend
from dirax.backends import numpy_ref
from dirax.compile import compile_graph
from dirax.ir import verify
from dirax.transforms.ad import ad_transform

SHAPE = (9, 6)

# Total operations on bounded inputs: each maps reals to bounded reals without NaN.
UNARY = {
    "sin": lambda a: dx.sin(a),
    "cos": lambda a: dx.cos(a),
    "exp": lambda a: dx.exp(dx.sin(a)),
    "log": lambda a: dx.log(1.0 + a * a),
    "sqrt": lambda a: dx.sqrt(1.0 + a * a),
    "tan": lambda a: dx.tan(0.5 * dx.sin(a)),
    "neg": lambda a: -a,
    "sq": lambda a: dx.sin(a) ** 2,
    "pow": lambda a: dx.pow(1.0 + a * a, 0.7),
    "inv": lambda a: 1.0 / (1.5 + dx.sin(a)),
}
BINARY = {
    "add": lambda a, b: a + b,
    "sub": lambda a, b: a - b,
    "mul": lambda a, b: dx.sin(a * b),
    "div": lambda a, b: a / (1.0 + b * b),
    "atan2": lambda a, b: dx.atan2(a, 1.0 + b * b),
    "powt": lambda a, b: dx.pow(1.2 + dx.sin(a), dx.cos(b)),
}

recipes = st.lists(
    st.one_of(
        st.tuples(st.sampled_from(sorted(UNARY)), st.integers(0, 50)),
        st.tuples(st.sampled_from(sorted(BINARY)), st.integers(0, 50), st.integers(0, 50)),
    ),
    min_size=1,
    max_size=12,
)


def make_program(recipe):
    @dx.program(params={"a": dx.param(0.4), "b": dx.param((0.3, -0.7))})
    def prog(x, y, p):
        pool = [x * 0.1, y * 0.1, p.a, p.b.x, p.b.y, p.a * x * 0.05]
        for step in recipe:
            name, *idx = step
            args = [pool[i % len(pool)] for i in idx]
            fn = UNARY.get(name) or BINARY[name]
            pool.append(fn(*args))
        return dx.vec2(pool[-1], pool[-1] * p.b.x + pool[-2])

    return prog


PARAMS = {"a": np.array([0.4]), "b": np.array([0.3, -0.7])}


def _ad(program, cot, module=numpy_ref, dtype=np.float64):
    graph = compile_graph(program, "ad")
    inputs = {f"cot:{i}": cot[..., i] for i in range(cot.shape[-1])}
    opts = {"dtype": dtype} if module is numpy_ref else {}
    sums = module.evaluate(graph, SHAPE, PARAMS, inputs, **opts).sums
    return np.array([float(s) for s in sums])


def _fd(program, cot, h=1e-5):
    graph = compile_graph(program)
    flat = [(k, i) for k in ("a", "b") for i in range(PARAMS[k].size)]
    out = []
    for k, i in flat:
        vals = []
        for sgn in (1, -1):
            moved = {n: v.copy() for n, v in PARAMS.items()}
            moved[k][i] += sgn * h
            f = numpy_ref.evaluate(graph, SHAPE, moved, dtype=np.float64).fields
            vals.append(sum(np.sum(c * cot[..., j]) for j, c in enumerate(f)))
        out.append((vals[0] - vals[1]) / (2 * h))
    return np.array(out)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(recipe=recipes, seed=st.integers(0, 2**16))
def test_ad_matches_central_differences_on_continuous_programs(recipe, seed):
    program = make_program(recipe)
    cot = np.random.default_rng(seed).normal(size=(SHAPE[1], SHAPE[0], 2))
    grad_graph = compile_graph(program, "ad")
    verify(grad_graph)  # the verifier runs after the pass
    got, want = _ad(program, cot), _fd(program, cot)
    np.testing.assert_allclose(got, want, rtol=1e-4, atol=1e-5 * (1 + np.abs(want).max()))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(recipe=recipes, seed=st.integers(0, 2**16))
def test_ad_matches_jax_grad_of_the_lowering(recipe, seed):
    program = make_program(recipe)
    cot = np.random.default_rng(seed).normal(size=(SHAPE[1], SHAPE[0], 2)).astype(np.float32)
    forward = jax_backend.lower(compile_graph(program), SHAPE)

    def loss(a, b):
        fields, _ = forward({"a": a, "b": b}, {}, 0)
        return sum(jnp.sum(f * cot[..., i]) for i, f in enumerate(fields))

    ga, gb = jax.grad(loss, argnums=(0, 1))(jnp.array([0.4]), jnp.array([0.3, -0.7]))
    want = np.concatenate([np.asarray(ga), np.asarray(gb)])
    got = _ad(program, cot, module=jax_backend)
    np.testing.assert_allclose(got, want, rtol=2e-3, atol=2e-3 * (1 + np.abs(want).max()))


@dx.program(params={"c": dx.param(4.0), "r": dx.param(2.5), "k": dx.param(0.8)})
def kinked(x, y, p):
    d = dx.sqrt((x - p.c) ** 2 + (y - 3.0) ** 2)
    body = dx.clamp(p.r - d, 0.0, 1.0) + dx.abs(x - p.c) * p.k
    flag = dx.select(d < p.r, p.k * 2.0, p.k)  # jump in value; AD sees only the branch
    return body + flag + dx.fract(x * 0.3 + p.k) + dx.floor(y * 0.5 + p.c)


def test_ad_through_c0_and_jumps_is_the_derivative_of_the_taken_branch():
    """AD of min/max/abs/select/fract/floor: exact where smooth; no Dirac term at jumps."""
    cot = np.ones((SHAPE[1], SHAPE[0]))
    program = kinked
    graph = compile_graph(program, "ad")
    params = {"c": np.array([4.0]), "r": np.array([2.5]), "k": np.array([0.8])}
    sums = numpy_ref.evaluate(graph, SHAPE, params, {"cot:0": cot}, dtype=np.float64).sums
    got = np.array([float(s) for s in sums])
    # analytic, pixel by pixel, with the branch each pixel takes
    x = np.arange(SHAPE[0]) + 0.5
    y = (np.arange(SHAPE[1]) + 0.5)[:, None]
    d = np.sqrt((x - 4.0) ** 2 + (y - 3.0) ** 2)
    ramp = (2.5 - d > 0) & (2.5 - d < 1)
    dd_dc = -(x - 4.0) / d
    d_dc = np.where(ramp, -dd_dc, 0) + np.where(x - 4.0 >= 0, -0.8, 0.8) * 1.0
    d_dr = np.where(ramp, 1.0, 0.0)
    d_dk = np.abs(x - 4.0) + np.where(d < 2.5, 2.0, 1.0) + 1.0
    want = np.array([d_dc.sum(), np.broadcast_to(d_dr, d.shape).sum(), d_dk.sum()])
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)


def test_gradient_is_zero_through_a_jump():
    """The baseline Aδ beats: moving a disk's edge changes the image, AD says nothing."""

    @dx.program(params={"r": dx.param(3.0)})
    def disk(x, y, p):
        return dx.select((x - 4.5) ** 2 + (y - 3.0) ** 2 < p.r**2, 1.0, 0.0)

    grads = disk.vjp({}, np.ones((6, 9)), method="ad", backend="numpy")
    assert float(grads["r"]) == 0.0
    fd = disk.vjp({}, np.ones((6, 9)), method="fd", backend="numpy", step=0.3)
    assert float(fd["r"]) > 1.0


def test_unused_parameter_gets_an_exact_zero_and_shapes_follow_params():
    @dx.program(params={"a": dx.param(1.0), "unused": dx.param((1.0, 2.0, 3.0))})
    def prog(x, y, p):
        return dx.vec3(p.a * x, p.a, 1.0)

    g = prog.vjp({}, np.ones((2, 3, 3)), backend="numpy")
    assert g["unused"].shape == (3,) and not g["unused"].any()
    assert g["a"].shape == () and float(g["a"]) == pytest.approx(2 * (0.5 + 1.5 + 2.5) + 6)


def test_ad_graph_is_verified_and_records_its_roles():
    graph = ad_transform(kinked.graph)
    assert verify(graph) is graph
    assert graph.inputs == ("cot:0",)
    assert graph.output_names == ("grad:c:0", "grad:r:0", "grad:k:0")
    assert graph.record.sums.outputs == (0, 1, 2)
    assert graph.record.gradient.wrt == (("c", 0), ("r", 0), ("k", 0))
