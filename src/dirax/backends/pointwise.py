"""Stencil graphs made pointwise: every NEIGHBOR read of a computed value becomes that value's
computation repeated at the shifted sample. A lowering aid for array backends.

NEIGHBOR(x, a, o) reads x at index i + o along axis a. Inside an evaluated region with a halo
as wide as the stencil radius (how every backend evaluates; `backends.grid`), that read never
clamps, so it equals x's own cone evaluated with every leaf moved by o along a: AXIS reads the
shifted index, INPUT and RANDOM their values there. After this pass NEIGHBOR appears only on
leaves (a chain of reads of one leaf, at most one per axis), so each sample's values depend on
that sample's indices alone, and a backend can evaluate the graph on any list of samples (the
sparse Aδ lowering, `backends.jax.sparse`). The cost: a value read at several offsets is
computed once per offset; hash-consing shares what does not depend on the shift.
"""

from __future__ import annotations

from functools import lru_cache

from dirax.ir.graph import Graph, GraphRecord
from dirax.ir.node import GraphBuilder, Node
from dirax.ir.ops import LEAF, Op

Shift = tuple[int, ...]


@lru_cache(maxsize=16)
def pointwise_graph(graph: Graph) -> Graph:
    """`graph` with every NEIGHBOR of a non-leaf replaced by its source's shifted copy."""
    zero = (0,) * len(graph.axes)
    # demand: the shifts at which each node is needed, from the outputs down
    needed: dict[int, set[Shift]] = {o.id: {zero} for o in graph.outputs}
    for node in reversed(graph.nodes):
        for shift in needed.get(node.id, ()):
            if node.op is Op.NEIGHBOR:
                axis, offset = node.arg
                needed.setdefault(node.src[0].id, set()).add(_moved(shift, axis, offset))
            else:
                for s in node.src:
                    needed.setdefault(s.id, set()).add(shift)
    b = GraphBuilder()
    new: dict[tuple[int, Shift], Node] = {}
    for node in graph.nodes:
        for shift in sorted(needed.get(node.id, ())):
            if node.op in LEAF:
                value = _leaf_at(b, node, shift)
            elif node.op is Op.NEIGHBOR:
                axis, offset = node.arg
                value = new[(node.src[0].id, _moved(shift, axis, offset))]
            else:
                value = b.node(node.op, *(new[(s.id, shift)] for s in node.src), arg=node.arg)
            new[(node.id, shift)] = value
    return Graph(
        f"{graph.name}.pointwise",
        tuple(new[(o.id, zero)] for o in graph.outputs),
        graph.axes,
        graph.params,
        graph.output_names,
        inputs=graph.inputs,
        record=GraphRecord(sums=graph.record.sums),
    )


def _moved(shift: Shift, axis: int, offset: int) -> Shift:
    out = list(shift)
    out[axis] += offset
    return tuple(out)


def _leaf_at(b: GraphBuilder, node: Node, shift: Shift) -> Node:
    """The leaf read at `shift`: a chain of NEIGHBOR reads, one per shifted axis (constants
    and parameters are the same everywhere, and the builder returns them unshifted)."""
    value = b.leaf(node.op, node.arg) if node.op is not Op.CONST else b.const(node.arg)
    for axis, offset in enumerate(shift):
        if offset:
            value = b.node(Op.NEIGHBOR, value, arg=(axis, offset))
    return value


def leaf_shift(node: Node) -> tuple[Node, dict[int, int]]:
    """(the leaf, its shift) of a NEIGHBOR chain over a leaf, as `pointwise_graph` writes them."""
    offsets: dict[int, int] = {}
    while node.op is Op.NEIGHBOR:
        axis, offset = node.arg
        offsets[axis] = offsets.get(axis, 0) + offset
        node = node.src[0]
    if node.op not in LEAF:
        raise ValueError(f"not a pointwise graph: NEIGHBOR of {node.op.name}")
    return node, offsets
