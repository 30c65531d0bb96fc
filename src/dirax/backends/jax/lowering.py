"""The JAX lowering table and the fusion barriers, shared by the dense and the sparse lowering.

The table maps each op to a `jax.numpy` call: the semantics table's own definitions
(`ir.semantics.pointwise_table`), so JAX computes what NumPy defines. The graph is walked once
at trace time (`common.run_graph`), so XLA sees a flat elementwise program and fuses it.

XLA fuses a value into every consumer that reads it, recomputing it in each; on a gradient
graph, where thousands of values are read many times, that duplication multiplies the size of
the program, its compile time and its run time (the measurement is in benchmarks/RESULTS.md,
"moved from the docstrings"). So each value that is shared and costly to recompute
(`barrier_nodes`) is materialized behind a fusion barrier (`barrier`): a conditional on a
predicate XLA cannot fold (`opaque_false`), whose boundary XLA does not fuse across.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache
from typing import Any

import jax
import jax.numpy as jnp

from dirax.ir.graph import Graph
from dirax.ir.node import Node
from dirax.ir.ops import LEAF, Op
from dirax.ir.semantics import pointwise_table

# The lowering table: the semantics table's own definitions, over jax.numpy.
LOWERING = pointwise_table(jnp)
# Read by each lowering's leaf reader, because they need the grid.
GRID_OPS = LEAF | frozenset({Op.NEIGHBOR})
SUPPORTED = frozenset(LOWERING) | GRID_OPS

# A value read by several nodes is materialized once its unmaterialized cone holds this many
# ops: below, recomputing it in registers beats a round trip through memory (measured on the
# 10-ring program: 8-16 keeps the forward render at full speed and its Aδ graph fast).
BARRIER_COST = 12


def opaque_false():
    """A false predicate XLA cannot fold (a draw in [0, 1) compared with -1) and that `vmap`
    never batches (it reads no input), so a `lax.cond` on it stays a real conditional."""
    return jax.lax.rng_uniform(jnp.float32(0.0), jnp.float32(1.0), ()) < -1.0


def barrier(value, never):
    """`value`, materialized: XLA does not fuse across a conditional's boundary, so consumers
    read the buffer instead of each recomputing the value. Both branches have value's type;
    the first never runs (`never` is an `opaque_false()`)."""
    return jax.lax.cond(never, jnp.zeros_like, lambda v: v, value)


@lru_cache(maxsize=64)
def barrier_nodes(graph: Graph) -> frozenset[int]:
    """Ids of the nodes to materialize: read more than once and costing at least
    BARRIER_COST ops to recompute from the nearest materialized values (leaves are free)."""
    uses: dict[int, int] = {}
    for node in graph.nodes:
        for s in node.src:
            uses[s.id] = uses.get(s.id, 0) + 1
    cost: dict[int, int] = {}
    chosen = set()
    for node in graph.nodes:
        if node.op in LEAF:
            cost[node.id] = 0
            continue
        c = 1 + sum(cost[s.id] for s in node.src)
        if uses.get(node.id, 0) > 1 and c >= BARRIER_COST:
            chosen.add(node.id)
            c = 0
        cost[node.id] = c
    return frozenset(chosen)


def barriers_for(graph: Graph) -> Callable[[Node, Any], Any] | None:
    """The `finish` step of `common.run_graph` that puts `graph`'s chosen values behind a
    barrier (scalars are left alone: nothing to materialize); None when none is chosen."""
    chosen = barrier_nodes(graph)
    if not chosen:
        return None
    never = opaque_false()

    def finish(node: Node, value):
        if node.id in chosen and jnp.ndim(value) > 0:
            return barrier(value, never)
        return value

    return finish
