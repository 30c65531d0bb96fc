"""The reverse sweep shared by every gradient transform (classic AD now, Aδ later).

Given a graph and a rule table keyed by `Op`, builds a new graph whose outputs are the
per-sample adjoint densities of every parameter component, seeded by one cotangent INPUT per
output. The backends sum those densities over the grid (graph.meta["sum_outputs"]), so one
evaluation gives the whole vector-Jacobian product: cost O(1) in the number of parameters.

Walks the graph once in reverse topological order (iterative, shared nodes once), skips nodes
no parameter reaches, and keeps zeros symbolic (`None`) so they cost nothing.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from dirax.analysis import Dependence, analyze, stencil_radius
from dirax.ir.graph import Graph
from dirax.ir.node import GraphBuilder, Node
from dirax.ir.ops import DType, Op


def copy_into(builder: GraphBuilder, graph: Graph) -> dict[int, Node]:
    """Rebuild every node of `graph` in `builder`; returns old node id -> new node."""
    new: dict[int, Node] = {}
    for node in graph.nodes:
        if node.op is Op.CONST:
            new[node.id] = builder.const(node.arg)
        elif not node.src:
            new[node.id] = builder.leaf(node.op, node.arg, node.loc)
        else:
            src = [new[s.id] for s in node.src]
            new[node.id] = builder.node(node.op, *src, arg=node.arg, loc=node.loc)
    return new


@dataclass
class SweepContext:
    """What a rule may use: the builder, the forward nodes (rebuilt) and the analyses."""

    b: GraphBuilder
    graph: Graph
    new: dict[int, Node]
    dep: Dependence

    def of(self, node: Node) -> Node:
        return self.new[node.id]

    # small builders so rules read like their math
    def add(self, x: Node, y: Node) -> Node:
        return self.b.node(Op.ADD, x, y)

    def mul(self, x: Node, y: Node) -> Node:
        return self.b.node(Op.MUL, x, y)

    def div(self, x: Node, y: Node) -> Node:
        return self.b.node(Op.DIV, x, y)

    def neg(self, x: Node) -> Node:
        return self.b.node(Op.NEG, x)

    def const(self, v: float) -> Node:
        return self.b.const(v)

    def where(self, cond: Node, x: Node, y: Node) -> Node:
        return self.b.node(Op.SELECT, cond, x, y)


# A rule gets (context, forward node, its adjoint) and returns one adjoint (or None) per source.
Rule = Callable[[SweepContext, Node, Node], tuple[Node | None, ...]]


def gradient_graph(
    graph: Graph, rules: dict[Op, Rule], name: str, context: type[SweepContext] = SweepContext
) -> Graph:
    """The graph of per-sample parameter adjoint densities, for cotangents "cot:<i>"."""
    b = GraphBuilder()
    dep = analyze(graph)
    new = copy_into(b, graph)
    ctx = context(b, graph, new, dep)
    cot_names = tuple(f"cot:{i}" for i in range(len(graph.outputs)))
    adjoint: dict[int, Node] = {}
    for out, cname in zip(graph.outputs, cot_names, strict=True):
        if dep.params[out.id]:
            seed = b.leaf(Op.INPUT, cname)
            adjoint[out.id] = ctx.add(adjoint[out.id], seed) if out.id in adjoint else seed
    for node in reversed(graph.nodes):
        adj = adjoint.get(node.id)
        if adj is None or not node.src:
            continue
        contributions = rules[node.op](ctx, node, adj)
        for s, c in zip(node.src, contributions, strict=True):
            if c is None or s.dtype is not DType.FLOAT or not dep.params[s.id]:
                continue
            adjoint[s.id] = ctx.add(adjoint[s.id], c) if s.id in adjoint else c
    outputs, names = [], []
    param_nodes = {n.arg: n for n in graph.nodes if n.op is Op.PARAM}
    for spec in graph.params:
        for i in range(spec.size):
            leaf = param_nodes.get((spec.name, i))
            grad = adjoint.get(leaf.id) if leaf is not None else None
            outputs.append(grad if grad is not None else b.const(0.0))
            names.append(f"grad:{spec.name}:{i}")
    return Graph(
        name,
        tuple(outputs),
        graph.axes,
        graph.params,
        tuple(names),
        inputs=cot_names,
        meta={
            "sum_outputs": tuple(range(len(outputs))),
            "sum_pad": stencil_radius(graph),
            "forward": graph,
        },
    )
