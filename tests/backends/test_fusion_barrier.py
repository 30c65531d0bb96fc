"""Fusion barriers in the JAX lowering: shared, costly values are materialized once, the
barriers survive `jax.vmap` and an outer `jax.jit`, and they never change a value."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from dirax.backends import jax as jax_backend
from dirax.backends import numpy_ref
from dirax.compile import compile_graph
from dirax.dsl.params import resolve
from dirax.ir import Graph, GraphBuilder, Op, ParamSpec
from dirax.shaders import ring


def _shared_graph(chain: int) -> Graph:
    """v = sin(sin(...(x*p))) with `chain` sines, read twice (v*v + v), beside a cheap shared
    value w = x + p read twice (w*w)."""
    b = GraphBuilder()
    x = b.leaf(Op.AXIS, 0)
    p = b.leaf(Op.PARAM, ("p", 0))
    v = b.node(Op.MUL, x, p)
    for _ in range(chain):
        v = b.node(Op.SIN, v)
    w = b.node(Op.ADD, x, p)
    out = b.node(Op.ADD, b.node(Op.ADD, b.node(Op.MUL, v, v), v), b.node(Op.MUL, w, w))
    spec = ParamSpec("p", 1, (0.3,), (-1.0,), (1.0,))
    return Graph(f"shared{chain}", (out,), ("x",), (spec,)), v, w


def test_only_shared_costly_values_get_a_barrier():
    graph, v, w = _shared_graph(chain=jax_backend.BARRIER_COST)
    chosen = jax_backend.barrier_nodes(graph)
    assert v.id in chosen
    assert w.id not in chosen  # two ops: cheaper to recompute than to store
    short, _, _ = _shared_graph(chain=2)
    assert not jax_backend.barrier_nodes(short)


def _conditionals(compiled) -> int:
    return compiled.as_text().count("conditional(")


def test_gradient_graph_keeps_its_barriers_under_vmap_and_jit():
    graph = compile_graph(ring, "adelta")
    assert jax_backend.barrier_nodes(graph)
    shape = (24, 20)
    fn = jax_backend.lower(graph, shape)
    params = {
        k: jnp.asarray(v, jnp.float32) for k, v in resolve(ring.params, None, ring.name).items()
    }
    cot = {name: jnp.ones((20, 24), jnp.float32) for name in graph.inputs}
    seed = np.uint32(0)
    assert _conditionals(fn.lower(params, cot, seed).compile()) > 0

    batch = {k: jnp.stack([v, v * 1.01]) for k, v in params.items()}
    batched = jax.jit(jax.vmap(lambda p: fn(p, cot, seed)[1]))
    assert _conditionals(batched.lower(batch).compile()) > 0
    sums = batched(batch)
    assert sums.shape[0] == 2 and np.isfinite(np.asarray(sums)).all()


def test_barriers_do_not_change_values(rng):
    graph = compile_graph(ring, "adelta")
    shape = (31, 17)
    params = resolve(ring.params, None, ring.name)
    cot = {name: rng.uniform(-1, 1, (17, 31)).astype(np.float32) for name in graph.inputs}
    ours = jax_backend.evaluate(graph, shape, params, cot).sums
    ref = numpy_ref.evaluate(graph, shape, params, cot).sums
    np.testing.assert_allclose(ours, ref, rtol=2e-3, atol=2e-3)
