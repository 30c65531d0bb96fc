"""The sparse JAX lowering of Aδ graphs: the full graph only at the flagged samples, the same
sums as the dense lowering and the NumPy reference, under jit, vmap and random variables."""

from __future__ import annotations

from dataclasses import replace

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import dirax as dx
from dirax.backends import jax as jax_backend
from dirax.backends import numpy_ref
from dirax.backends.jax import sparse as jax_sparse
from dirax.compile import compile_graph
from dirax.ir import Graph
from dirax.ir.flip_free import flip_free_of

SHAPE = (40, 30)


@dx.program(
    params={
        "c0": dx.param((14.0, 12.0)),
        "r0": dx.param(8.5),
        "c1": dx.param((24.0, 16.0)),
        "r1": dx.param(7.2),
        "col": dx.param((0.2, 0.7, 0.4)),
    }
)
def discs(x, y, p):
    d0 = dx.length(dx.vec2(x, y) - p.c0)
    d1 = dx.length(dx.vec2(x, y) - p.c1)
    ring = (d0 < p.r0) & (d0 > p.r0 * 0.5)
    color = dx.select(ring, p.col, dx.vec3(1.0))
    return dx.select(d1 < p.r1, p.col * 0.5 + x * 0.01, color)


PARAMS = {k: np.asarray(v, np.float32).reshape(-1) for k, v in discs.defaults.items()}


def cotangents(seed):
    cot = np.random.default_rng(seed).uniform(-1, 1, size=(3, SHAPE[1], SHAPE[0]))
    return {f"cot:{i}": cot[i].astype(np.float32) for i in range(3)}


def sparse(graph: Graph):
    """The sparse lowering, which `jax_backend.lower` picks only for grids of 2^14 samples."""
    return jax_sparse.lower_sparse(graph, SHAPE, flip_free_of(graph))


def dense(graph: Graph) -> Graph:
    """The same graph without its flip-free record: the dense tiled lowering."""
    record = replace(graph.record, flip_free=None)
    names = graph.output_names
    return Graph(graph.name, graph.outputs, graph.axes, graph.params, names, graph.inputs, record)


def moved(**changes):
    return {**PARAMS, **{k: np.asarray(v, np.float32).reshape(-1) for k, v in changes.items()}}


CASES = {
    "default": PARAMS,
    "overlapping": moved(c1=(18.0, 13.0), r1=9.0),
    "off the grid": moved(c0=(-40.0, -40.0), c1=(90.0, 80.0)),  # nothing flags
    "edge at the border": moved(c0=(2.0, 28.0), r0=6.0),
}


@pytest.mark.parametrize("case", CASES, ids=list(CASES))
def test_sparse_sums_match_dense_and_numpy(case):
    graph = compile_graph(discs, "adelta")
    assert flip_free_of(graph) is not None
    params, inputs = CASES[case], cotangents(0)
    got = np.asarray(sparse(graph)(params, inputs, np.uint32(0))[1])
    want_dense = np.asarray(jax_backend.lower(dense(graph), SHAPE)(params, inputs, 0)[1])
    want = np.array(numpy_ref.evaluate(graph, SHAPE, params, inputs, dtype=np.float64).sums)
    scale = np.max(np.abs(want)) + 1e-6
    np.testing.assert_allclose(got, want_dense, atol=2e-6 * scale)
    np.testing.assert_allclose(got, want, atol=2e-6 * scale)


def test_lower_takes_the_sparse_path_for_a_recorded_graph(monkeypatch):
    calls = []
    real = jax_sparse.lower_sparse

    def spy(*args):
        calls.append(args[0].name)
        return real(*args)

    monkeypatch.setattr(jax_sparse, "lower_sparse", spy)
    graph = compile_graph(discs, "adelta")
    jax_backend.lower(graph, (41, 30))  # too small: dense (shapes no other test lowers)
    jax_backend.lower(graph, (160, 120))
    jax_backend.lower(dense(graph), (160, 120))  # no record
    assert calls == [graph.name]


def test_many_chunks_give_the_same_sums(monkeypatch):
    graph = compile_graph(discs, "adelta")
    params, inputs = CASES["overlapping"], cotangents(2)
    want = np.asarray(jax_backend.lower(dense(graph), SHAPE)(params, inputs, 0)[1])
    monkeypatch.setattr(jax_sparse, "CHUNK", 16)  # read when the function is traced
    fn = jax_sparse.lower_sparse(graph, SHAPE, flip_free_of(graph))
    masked = jax_backend.lower(flip_free_of(graph).masked, SHAPE)
    flagged = int(np.sum(masked(params, inputs, 0)[0]))
    assert flagged > 4 * 16  # several trips of the loop
    got = np.asarray(fn(params, inputs, np.uint32(0))[1])
    np.testing.assert_allclose(got, want, atol=2e-6 * np.max(np.abs(want)))


def test_vmap_over_parameter_sets_matches_each_call():
    graph = compile_graph(discs, "adelta")
    fn = sparse(graph)
    inputs = cotangents(3)
    sets = [CASES[c] for c in CASES]
    batch = {k: jnp.stack([s[k] for s in sets]) for k in PARAMS}
    batched = jax.vmap(lambda p: fn(p, inputs, np.uint32(0))[1])(batch)
    for i, params in enumerate(sets):
        one = np.asarray(fn(params, inputs, np.uint32(0))[1])
        np.testing.assert_allclose(np.asarray(batched[i]), one, atol=2e-6 * np.max(np.abs(one)))


def test_random_variables_are_read_at_the_shifted_samples():
    program = dx.with_random_variables(discs, scale=0.5)
    graph = compile_graph(program, "adelta")
    assert flip_free_of(graph) is not None
    assert any(n.op.name == "RANDOM" for n in graph.nodes)
    params = {k: np.asarray(v, np.float32).reshape(-1) for k, v in program.defaults.items()}
    inputs = cotangents(4)
    got = np.asarray(sparse(graph)(params, inputs, np.uint32(7))[1])
    want = np.array(numpy_ref.evaluate(graph, SHAPE, params, inputs, seed=7).sums)
    np.testing.assert_allclose(got, want, atol=2e-6 * np.max(np.abs(want)))


def test_jax_function_on_a_large_grid_takes_the_sparse_path_under_grad_and_vmap(monkeypatch):
    # 176x112 = 19,712 samples: `lower` picks the sparse lowering for the Aδ backward pass
    size = (176, 112)
    calls = []
    real = jax_sparse.lower_sparse
    monkeypatch.setattr(jax_sparse, "lower_sparse", lambda *a: calls.append(a[1]) or real(*a))
    f = dx.jax_function(discs, *size, method="adelta")
    rng = np.random.default_rng(5)
    target = jnp.asarray(rng.uniform(0, 1, (size[1], size[0], 3)), jnp.float32)

    def loss(p):
        return jnp.sum((f(p) - target) ** 2)

    base = {k: jnp.asarray(v) for k, v in PARAMS.items()}
    got = jax.grad(loss)(base)
    assert calls == [size]
    cot = 2 * (np.asarray(f(base)) - np.asarray(target))
    want = discs.vjp(PARAMS, cot, method="adelta", backend="numpy", dtype="float64")
    for name in ("c0", "r0", "c1", "r1"):
        np.testing.assert_allclose(
            np.asarray(got[name]).reshape(-1), want[name].reshape(-1), rtol=1e-3, atol=1e-2
        )
    moved = {**base, "r1": base["r1"] + 1.5}
    batch = jax.tree.map(lambda a, b: jnp.stack([a, b]), base, moved)
    batched = jax.vmap(jax.grad(loss))(batch)
    np.testing.assert_allclose(np.asarray(batched["r0"][0]), np.asarray(got["r0"]), rtol=1e-5)


@pytest.mark.parametrize(
    "length, where",
    [
        (100, []),  # nothing flagged
        (100, list(range(100))),  # everything, with a partial last word
        (96, [0, 31, 32, 63, 95]),  # word boundaries
        (1000, "random"),
    ],
)
def test_ranked_finds_the_flagged_samples_in_index_order(length, where):
    if where == "random":
        where = sorted(np.random.default_rng(5).choice(length, 137, replace=False))
    flagged = np.zeros(length, bool)
    flagged[where] = True
    words, counts, ends = jax_sparse._flag_words(jnp.asarray(flagged))
    assert int(ends[-1]) == len(where)
    ranks = jnp.arange(max(len(where), 1), dtype=jnp.int32)
    got = np.asarray(jax.jit(jax_sparse._ranked)(words, counts, ends, ranks))
    np.testing.assert_array_equal(got[: len(where)], np.nonzero(flagged)[0])
