"""Stencil graphs made pointwise: the same values, with NEIGHBOR left only on leaves."""

from __future__ import annotations

import numpy as np
import pytest

from dirax.backends import numpy_ref
from dirax.backends.pointwise import leaf_shift, pointwise_graph
from dirax.compile import compile_graph
from dirax.ir import Op
from dirax.ir.ops import LEAF
from tests.backends.test_jax_sparse import PARAMS, SHAPE, cotangents, discs
from tests.backends.test_tiling import _stencil_graph


def _only_leaf_reads(graph) -> bool:
    return all(
        n.src[0].op in LEAF or n.src[0].op is Op.NEIGHBOR
        for n in graph.nodes
        if n.op is Op.NEIGHBOR
    )


def test_a_two_level_stencil_gives_the_same_fields():
    graph = _stencil_graph()
    flat = pointwise_graph(graph)
    assert _only_leaf_reads(flat) and not _only_leaf_reads(graph)
    params = {"p": np.array([0.3])}
    want = numpy_ref.evaluate(graph, (11, 7), params).fields
    got = numpy_ref.evaluate(flat, (11, 7), params).fields
    np.testing.assert_array_equal(got[0], want[0])


def test_an_adelta_graph_gives_the_same_sums():
    graph = compile_graph(discs, "adelta")
    flat = pointwise_graph(graph)
    assert _only_leaf_reads(flat)
    inputs = cotangents(1)
    want = numpy_ref.evaluate(graph, SHAPE, PARAMS, inputs, dtype=np.float64).sums
    got = numpy_ref.evaluate(flat, SHAPE, PARAMS, inputs, dtype=np.float64).sums
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_leaf_shift_sums_a_chain_and_refuses_computed_values():
    graph = _stencil_graph()
    chains = [n for n in pointwise_graph(graph).nodes if n.op is Op.NEIGHBOR]
    leaf, offsets = leaf_shift(chains[-1])
    assert leaf.op is Op.AXIS and set(offsets.values()) <= {-1, 1}
    computed = next(n for n in graph.nodes if n.op is Op.NEIGHBOR and n.src[0].op is Op.SIN)
    with pytest.raises(ValueError, match="not a pointwise graph"):
        leaf_shift(computed)
