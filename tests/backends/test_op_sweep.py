"""Op sweep driven by one table: every op, NumPy (float64 and float32) vs JAX, forward values.

Each record builds a one-op graph over INPUT fields drawn from the op's domain; the NumPy
float64 run is the reference (it is the semantics), and both float32 runs must match it.
"""

from __future__ import annotations

import numpy as np
import pytest

from dirax.backends import jax as jax_backend
from dirax.backends import numpy_ref
from dirax.ir import Graph, GraphBuilder, Op, ParamSpec, verify

SHAPE = (13, 7)  # x, y: odd sizes catch layout mistakes


def _uniform(lo, hi):
    return lambda rng: rng.uniform(lo, hi, size=tuple(reversed(SHAPE)))


ANY = _uniform(-3.0, 3.0)
POSITIVE = _uniform(0.1, 4.0)
SMALL = _uniform(-1.2, 1.2)


def AWAY_FROM_ZERO(rng):  # noqa: N802 - a sampler constant like the others
    return _uniform(0.5, 3.0)(rng) * rng.choice([-1.0, 1.0], size=tuple(reversed(SHAPE)))


def _cond(b, a):
    return b.node(Op.LT, a, b.const(0.0))


def _as_float(b, n):
    return b.node(Op.SELECT, n, b.const(1.0), b.const(0.0)) if n.dtype.value == "bool" else n


# op -> (samplers for the INPUT fields, how to build the op from input nodes, rtol for float32)
RECORDS = {
    Op.NEG: ([ANY], lambda b, a: b.node(Op.NEG, a), 1e-6),
    Op.ADD: ([ANY, ANY], lambda b, a, c: b.node(Op.ADD, a, c), 1e-6),
    Op.SUB: ([ANY, ANY], lambda b, a, c: b.node(Op.SUB, a, c), 1e-6),
    Op.MUL: ([ANY, ANY], lambda b, a, c: b.node(Op.MUL, a, c), 1e-6),
    Op.DIV: ([ANY, AWAY_FROM_ZERO], lambda b, a, c: b.node(Op.DIV, a, c), 1e-6),
    Op.POW: ([POSITIVE, ANY], lambda b, a, c: b.node(Op.POW, a, c), 1e-5),
    Op.SQRT: ([POSITIVE], lambda b, a: b.node(Op.SQRT, a), 1e-6),
    Op.EXP: ([ANY], lambda b, a: b.node(Op.EXP, a), 1e-6),
    Op.LOG: ([POSITIVE], lambda b, a: b.node(Op.LOG, a), 1e-6),
    Op.SIN: ([ANY], lambda b, a: b.node(Op.SIN, a), 1e-6),
    Op.COS: ([ANY], lambda b, a: b.node(Op.COS, a), 1e-6),
    Op.TAN: ([SMALL], lambda b, a: b.node(Op.TAN, a), 1e-5),
    Op.ATAN2: ([ANY, ANY], lambda b, a, c: b.node(Op.ATAN2, a, c), 1e-6),
    Op.ERF: ([ANY], lambda b, a: b.node(Op.ERF, a), 1e-6),
    Op.MIN: ([ANY, ANY], lambda b, a, c: b.node(Op.MIN, a, c), 1e-6),
    Op.MAX: ([ANY, ANY], lambda b, a, c: b.node(Op.MAX, a, c), 1e-6),
    Op.ABS: ([ANY], lambda b, a: b.node(Op.ABS, a), 1e-6),
    Op.LT: ([ANY, ANY], lambda b, a, c: _as_float(b, b.node(Op.LT, a, c)), 0),
    Op.LE: ([ANY, ANY], lambda b, a, c: _as_float(b, b.node(Op.LE, a, c)), 0),
    Op.GT: ([ANY, ANY], lambda b, a, c: _as_float(b, b.node(Op.GT, a, c)), 0),
    Op.GE: ([ANY, ANY], lambda b, a, c: _as_float(b, b.node(Op.GE, a, c)), 0),
    Op.EQ: ([ANY], lambda b, a: _as_float(b, b.node(Op.EQ, b.node(Op.FLOOR, a), b.const(1.0))), 0),
    Op.NE: ([ANY], lambda b, a: _as_float(b, b.node(Op.NE, b.node(Op.FLOOR, a), b.const(1.0))), 0),
    Op.AND: ([ANY, ANY], lambda b, a, c: _as_float(b, b.node(Op.AND, _cond(b, a), _cond(b, c))), 0),
    Op.OR: ([ANY, ANY], lambda b, a, c: _as_float(b, b.node(Op.OR, _cond(b, a), _cond(b, c))), 0),
    Op.NOT: ([ANY], lambda b, a: _as_float(b, b.node(Op.NOT, _cond(b, a))), 0),
    Op.SELECT: ([ANY, ANY, ANY], lambda b, a, c, d: b.node(Op.SELECT, _cond(b, a), c, d), 0),
    Op.FLOOR: ([ANY], lambda b, a: b.node(Op.FLOOR, a), 0),
    Op.FRACT: ([ANY], lambda b, a: b.node(Op.FRACT, a), 1e-5),
    Op.MOD: ([ANY, AWAY_FROM_ZERO], lambda b, a, c: b.node(Op.MOD, a, c), 1e-5),
    Op.SIGN: ([ANY], lambda b, a: b.node(Op.SIGN, a), 0),
    Op.NEIGHBOR: ([ANY], lambda b, a: b.node(Op.NEIGHBOR, a, arg=(1, -1)), 0),
    # leaves: built from nothing (the INPUT sampler list is empty except for INPUT itself)
    Op.INPUT: ([ANY], lambda b, a: a, 0),
    Op.CONST: ([], lambda b: b.const(2.5), 0),
    Op.AXIS: ([], lambda b: b.node(Op.MUL, b.leaf(Op.AXIS, 0), b.leaf(Op.AXIS, 1)), 1e-6),
    Op.PARAM: ([], lambda b: b.leaf(Op.PARAM, ("p", 1)), 1e-6),
    Op.RANDOM: ([], lambda b: b.leaf(Op.RANDOM, 3), 0),
}

PARAMS = (ParamSpec("p", 2, (0.25, -1.5), (-2.0, -2.0), (2.0, 2.0), True),)
PARAM_VALUES = {"p": np.array([0.25, -1.5])}


def test_the_table_covers_every_op():
    assert set(RECORDS) == set(Op)


def _one_op_graph(op, rng):
    samplers, build, rtol = RECORDS[op]
    b = GraphBuilder(fold_constants=False)
    names = tuple(f"in{i}" for i in range(len(samplers)))
    nodes = [b.leaf(Op.INPUT, n) for n in names]
    out = build(b, *nodes)
    graph = verify(Graph(f"sweep_{op.name}", (out,), ("x", "y"), PARAMS, inputs=names))
    fields = {n: s(rng) for n, s in zip(names, samplers, strict=True)}
    return graph, fields, rtol


@pytest.mark.parametrize("op", list(Op), ids=lambda op: op.name)
def test_numpy_and_jax_agree(op, rng):
    graph, fields, rtol = _one_op_graph(op, rng)
    assert op in {n.op for n in graph.nodes}
    ref = numpy_ref.evaluate(graph, SHAPE, PARAM_VALUES, fields, seed=7, dtype=np.float64)
    f32 = numpy_ref.evaluate(graph, SHAPE, PARAM_VALUES, fields, seed=7, dtype=np.float32)
    jx = jax_backend.evaluate(graph, SHAPE, PARAM_VALUES, fields, seed=7)
    want = ref.fields[0]
    assert want.shape == (SHAPE[1], SHAPE[0])
    assert np.all(np.isfinite(want))
    atol = 1e-6 if rtol else 0
    np.testing.assert_allclose(f32.fields[0], want, rtol=max(rtol, 1e-7), atol=atol)
    np.testing.assert_allclose(jx.fields[0], want, rtol=max(rtol, 1e-7), atol=atol)


def test_axis_values_are_pixel_centres():
    b = GraphBuilder()
    g = Graph("axes", (b.leaf(Op.AXIS, 0), b.leaf(Op.AXIS, 1)), ("x", "y"), ())
    for module in (numpy_ref, jax_backend):
        xs, ys = module.evaluate(g, (4, 3), {}).fields
        assert xs.shape == (3, 4)
        np.testing.assert_array_equal(xs[0], [0.5, 1.5, 2.5, 3.5])
        np.testing.assert_array_equal(ys[:, 0], [0.5, 1.5, 2.5])


def test_neighbor_reads_the_next_sample_and_evaluates_past_the_border():
    b = GraphBuilder()
    x = b.leaf(Op.AXIS, 0)
    g = Graph("nb", (b.node(Op.NEIGHBOR, x, arg=(0, 1)),), ("x", "y"), ())
    for module in (numpy_ref, jax_backend):
        (out,) = module.evaluate(g, (4, 2), {}).fields
        # the last column reads x = 4.5, outside the grid: the halo evaluates it for real
        np.testing.assert_array_equal(out[0], [1.5, 2.5, 3.5, 4.5])


def test_random_is_uniform_seeded_and_backend_independent():
    b = GraphBuilder()
    g = Graph("rnd", (b.leaf(Op.RANDOM, 0), b.leaf(Op.RANDOM, 1)), ("x", "y"), ())
    a0, a1 = numpy_ref.evaluate(g, (64, 64), {}, seed=1).fields
    j0, _ = jax_backend.evaluate(g, (64, 64), {}, seed=1).fields
    np.testing.assert_array_equal(a0, j0)
    assert a0.min() >= 0.0 and a0.max() < 1.0
    assert abs(a0.mean() - 0.5) < 0.02 and abs(a0.std() - 12**-0.5) < 0.02
    assert abs(np.corrcoef(a0.ravel(), a1.ravel())[0, 1]) < 0.05  # streams independent
    other = numpy_ref.evaluate(g, (64, 64), {}, seed=2).fields[0]
    assert not np.array_equal(a0, other)
    np.testing.assert_array_equal(a0, numpy_ref.evaluate(g, (64, 64), {}, seed=1).fields[0])
