"""Structured regions of a graph: nodes that belong together and that a transform treats as one.

The IR has no loop op. A ray-marching loop (`dx.raymarch`, dissertation §3.1) is traced as
ordinary nodes: the sphere-tracing iterations unrolled, then the signed distance function (SDF)
traced once more at the final position. What makes it a loop for the transforms is a
`MarchLoop` record in `graph.record.loops`, which names the nodes the implicit-function-
theorem rule needs. A transform that knows the record (ad, adelta) does not differentiate the
iterations: it cuts the adjoint at the loop's outputs and applies Eqs. 3.6 / 3.10 instead. A
transform that does not know it (smooth, or Aδ with gradient="unrolled", which writes no record)
sees plain nodes and differentiates the unrolled loop like any other program.

The records are given to a graph when it is built, and name that graph's nodes: a pass that
copies a graph into a new builder rebuilds them with `copy_loops`; one whose output is not a
copy of the graph drops them (`without_loops`).

Contract of a record (every field is a node of the program's builder; "at p" means evaluated at
the final position p = o + t d with t held fixed, i.e. with `t` as a constant):

    t          t at the closest approach of the march (NaN/zero-direction samples: t_max)
    hit        1.0 where the march converged (closest distance < 1e-6 t), else 0.0
    outputs    every loop output whose sources a loop-aware transform cuts: t, hit, the raw SDF
               gradient at p (3 nodes, the normal before normalisation) and the label, if any
    f0         the SDF at p, as the branches (min/max) decide there: sub-surface f0
    f1         the SDF at p with the closest min/max decision inverted (§3.1.4.3): f1
    cos        |<grad f0, d>| / (|grad f0| |d|): the tangent test of §3.1.4.2 reads cos <= 0.1
    gd0, gd1   d f0 / dt and d f1 / dt at p, i.e. <grad f, d>
    fx0, fx1   per sampling axis: d f0 / d axis and d f1 / d axis at p with t fixed
    decisions  one bool per min/max of the SDF at p (which operand it chose): a geometry
               discontinuity is sampled where one of them, or `hit`, differs between neighbours
    invalid    bool: the SDF was NaN somewhere along the march, or the direction has length 0;
               such samples render as misses and get no gradient
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Any

from dirax.ir.graph import Graph, GraphRecord, copy_node, topo_order
from dirax.ir.node import GraphBuilder, Node


@dataclass(frozen=True, eq=False)
class MarchLoop:
    """One `dx.raymarch` call: the nodes its gradient rule reads (see the module docstring)."""

    index: int
    t: Node
    hit: Node
    outputs: tuple[Node, ...]
    f0: Node
    f1: Node
    cos: Node
    gd0: Node
    gd1: Node
    fx0: tuple[Node, ...]
    fx1: tuple[Node, ...]
    decisions: tuple[Node, ...]
    invalid: Node

    def nodes(self) -> tuple[Node, ...]:
        """Every node the record names (a transform copies these along with the outputs)."""
        out: list[Node] = []
        for f in fields(self)[1:]:  # every field but `index` is a node or a tuple of nodes
            value = getattr(self, f.name)
            out.extend(value if isinstance(value, tuple) else (value,))
        return tuple(out)

    def mapped(self, node_map) -> MarchLoop:
        """The same record with every node replaced by `node_map(node)`."""
        changes: dict[str, Any] = {}  # field name -> a Node or a tuple of Nodes, as declared
        for f in fields(self)[1:]:
            value = getattr(self, f.name)
            changes[f.name] = (
                tuple(map(node_map, value)) if isinstance(value, tuple) else node_map(value)
            )
        return replace(self, **changes)


def march_loops(graph: Graph) -> tuple[MarchLoop, ...]:
    """The ray-marching loops recorded for `graph` (none for most programs)."""
    return graph.record.loops


def without_loops(record: GraphRecord) -> GraphRecord:
    """`record` without loop records: for a pass whose output is not a copy of the graph (a
    smoothed graph's nodes are statistics, not the loop's values), so no record can follow."""
    return replace(record, loops=())


def copy_loops(builder: GraphBuilder, graph: Graph, new: dict[int, Node], leaf=None) -> GraphRecord:
    """`graph.record` with its loop records rebuilt in `builder`, for a pass that copied `graph`
    with `copy_into(builder, graph, leaf)` into `new` (old node id -> new node; extended in
    place with the record's nodes that are not in the graph). A pass that copies a graph and
    keeps its record must call this, or the records would name nodes of the old graph."""
    loops = march_loops(graph)
    if not loops:
        return graph.record
    for node in topo_order([n for loop in loops for n in loop.nodes()]):
        if node.id not in new:
            new[node.id] = copy_node(builder, node, new, leaf)
    records = tuple(loop.mapped(lambda n: new[n.id]) for loop in loops)
    return replace(graph.record, loops=records)
