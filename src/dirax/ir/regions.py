"""Structured regions of a graph: nodes that belong together and that a transform treats as one.

The IR has no loop op. A ray-marching loop (`dx.raymarch`, dissertation §3.1) is traced as
ordinary nodes: the sphere-tracing iterations unrolled, then the signed distance function (SDF)
traced once more at the final position. What makes it a loop for the transforms is a
`MarchLoop` record in `graph.meta["raymarch"]`, which names the nodes the implicit-function-
theorem rule needs. A transform that knows the record (ad, adelta) does not differentiate the
iterations: it cuts the adjoint at the loop's outputs and applies Eqs. 3.6 / 3.10 instead. A
transform that does not know it (smooth, or Aδ with gradient="unrolled", which writes no record)
sees plain nodes and differentiates the unrolled loop like any other program.

`graph.meta["raymarch_outputs"]` holds the outputs the records were traced with: a pass that
copies a graph must move the records with `copy_loops`, and a transform refuses records whose
outputs are not the graph's own (`records_belong_to`), rather than mixing two graphs' nodes.

Contract of a record (every field is a node of the program's builder; "at p" means evaluated at
the final position p = o + t d with t held fixed, i.e. with `t` as a constant):

    t          t at the closest approach of the march (NaN/zero-direction samples: t_max)
    hit        1.0 where the march converged (closest distance < 4e-4 t), else 0.0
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

from dirax.ir.node import Node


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
        changes = {}
        for f in fields(self)[1:]:
            value = getattr(self, f.name)
            changes[f.name] = (
                tuple(map(node_map, value)) if isinstance(value, tuple) else node_map(value)
            )
        return replace(self, **changes)


def records_belong_to(graph) -> bool:
    """Whether `graph.meta`'s loop records were made for this graph: the meta names the outputs
    they were traced with (`raymarch_outputs`), and those are the graph's own nodes."""
    owner = graph.meta.get("raymarch_outputs")
    if owner is None or len(owner) != len(graph.outputs):
        return False
    return all(a is b for a, b in zip(owner, graph.outputs, strict=True))


def march_loops(meta: dict) -> tuple[MarchLoop, ...]:
    """The ray-marching loops recorded in a graph's meta (none for most programs)."""
    return tuple(meta.get("raymarch", ()))


def without_loops(meta: dict) -> dict:
    """`meta` without loop records: for a pass whose output is not a copy of the graph (a
    smoothed graph's nodes are statistics, not the loop's values), so no record can follow."""
    return {k: v for k, v in meta.items() if k not in ("raymarch", "raymarch_outputs")}


def copy_loops(builder, graph, new: dict[int, Node], leaf=None) -> dict:
    """`graph.meta` with its loop records rebuilt in `builder`, for a pass that copied `graph`
    with `copy_into(builder, graph, leaf)` into `new` (old node id -> new node; extended in
    place with the record's nodes that are not in the graph). A pass that copies a graph and
    keeps its meta must call this, or the records would name nodes of the old graph."""
    from dirax.ir.graph import copy_node, topo_order

    loops = march_loops(graph.meta)
    if not loops:
        return dict(graph.meta)
    for node in topo_order([n for loop in loops for n in loop.nodes()]):
        if node.id not in new:
            new[node.id] = copy_node(builder, node, new, leaf)
    outputs = tuple(new[o.id] for o in graph.outputs)
    records = tuple(loop.mapped(lambda n: new[n.id]) for loop in loops)
    return {**graph.meta, "raymarch": records, "raymarch_outputs": outputs}
