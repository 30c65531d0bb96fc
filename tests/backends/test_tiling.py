"""Tiled evaluation gives exactly the untiled result, for fields, neighbour reads and sums."""

from __future__ import annotations

import numpy as np
import pytest

import dirax as dx
from dirax.backends import jax as jax_backend
from dirax.backends import numpy_ref
from dirax.backends.grid import Grid, plan_tile_shape, tiles
from dirax.compile import compile_graph
from dirax.ir import Graph, GraphBuilder, Op, ParamSpec


@dx.program(params={"c": dx.param((20.0, 12.0)), "r": dx.param(9.0)})
def blob(x, y, p):
    d = dx.length(dx.vec2(x, y) - p.c)
    noise = dx.random() * 0.1
    return dx.vec2(dx.select(d < p.r, 1.0 + noise, noise), dx.sin(d / p.r))


def _stencil_graph():
    """sin(x*y*p) read at neighbours two levels deep, so the halo must be 2 wide."""
    b = GraphBuilder()
    x, y = b.leaf(Op.AXIS, 0), b.leaf(Op.AXIS, 1)
    p = b.leaf(Op.PARAM, ("p", 0))
    v = b.node(Op.SIN, b.node(Op.MUL, b.node(Op.MUL, x, y), p))
    n1 = b.node(Op.NEIGHBOR, v, arg=(0, 1))
    n2 = b.node(Op.NEIGHBOR, n1, arg=(1, -1))
    out = b.node(Op.ADD, b.node(Op.SUB, v, n1), n2)
    spec = ParamSpec("p", 1, (0.3,), (-1.0,), (1.0,))
    return Graph("stencil", (out,), ("x", "y"), (spec,))


def test_tiles_partition_the_region():
    region = Grid((37, 20), (-3, -1))
    shape = plan_tile_shape(region.shape, 100)
    assert np.prod(shape) <= 100
    covered = np.zeros((20, 37), dtype=int)
    for t in tiles(region, shape):
        covered[
            t.origin[1] + 1 : t.origin[1] + 1 + t.shape[1],
            t.origin[0] + 3 : t.origin[0] + 3 + t.shape[0],
        ] += 1
    assert (covered == 1).all()


@pytest.mark.parametrize("module", [numpy_ref, jax_backend], ids=["numpy", "jax"])
def test_tiled_render_equals_untiled(module):
    graph = blob.graph
    params = {"c": np.array([20.0, 12.0]), "r": np.array([9.0])}
    whole = module.evaluate(graph, (41, 27), params, seed=3, tile_samples=10**9).fields
    tiled = module.evaluate(graph, (41, 27), params, seed=3, tile_samples=97).fields
    for a, b in zip(whole, tiled, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("module", [numpy_ref, jax_backend], ids=["numpy", "jax"])
def test_tiled_neighbor_reads_are_exact(module):
    graph = _stencil_graph()
    params = {"p": np.array([0.3])}
    whole = module.evaluate(graph, (30, 19), params, tile_samples=10**9).fields[0]
    tiled = module.evaluate(graph, (30, 19), params, tile_samples=50).fields[0]
    np.testing.assert_allclose(tiled, whole, rtol=0, atol=1e-6)
    # and against a direct formula
    x = np.arange(30) + 0.5
    y = (np.arange(19) + 0.5)[:, None]

    def v(xx, yy):
        return np.sin(xx * yy * 0.3)

    expected = v(x, y) - v(x + 1, y) + v(x + 1, y - 1)
    np.testing.assert_allclose(whole, expected, atol=2e-5)


@pytest.mark.parametrize("module", [numpy_ref, jax_backend], ids=["numpy", "jax"])
def test_tiled_gradient_sums_equal_untiled(module, rng):
    graph = compile_graph(blob, "ad")
    cot = {f"cot:{i}": rng.normal(size=(27, 41)) for i in range(2)}
    params = {"c": np.array([20.0, 12.0]), "r": np.array([9.0])}
    whole = module.evaluate(graph, (41, 27), params, cot, seed=3, tile_samples=10**9).sums
    tiled = module.evaluate(graph, (41, 27), params, cot, seed=3, tile_samples=64).sums
    np.testing.assert_allclose(np.array(tiled), np.array(whole), rtol=1e-4, atol=1e-3)


def test_stencil_gradient_counts_samples_beyond_the_border(rng):
    """AD through NEIGHBOR: the halo's own dependence on p is summed, matching jax.grad."""
    import jax
    import jax.numpy as jnp

    from dirax.transforms.ad import ad_transform

    graph = _stencil_graph()
    grad_graph = ad_transform(graph)
    cot = rng.normal(size=(19, 30)).astype(np.float32)
    fwd = jax_backend.lower(graph, (30, 19))

    def loss(p):
        fields, _ = fwd({"p": p}, {}, 0)
        return jnp.sum(fields[0] * cot)

    want = float(jax.grad(loss)(jnp.array([0.3]))[0])
    for module in (numpy_ref, jax_backend):
        for tile in (10**9, 60):
            got = module.evaluate(
                grad_graph, (30, 19), {"p": np.array([0.3])}, {"cot:0": cot}, tile_samples=tile
            ).sums[0]
            assert float(got) == pytest.approx(want, rel=1e-3, abs=1e-2)


def test_large_graphs_get_smaller_tiles():
    from dirax.backends.jax.dense import (
        DEFAULT_TILE_SAMPLES,
        LARGE_GRAPH_TILE_SAMPLES,
        auto_tile_samples,
    )
    from dirax.compile import compile_graph
    from dirax.shaders import olympic_rings

    assert auto_tile_samples(compile_graph(olympic_rings)) == DEFAULT_TILE_SAMPLES
    assert auto_tile_samples(compile_graph(olympic_rings, "adelta")) == LARGE_GRAPH_TILE_SAMPLES
