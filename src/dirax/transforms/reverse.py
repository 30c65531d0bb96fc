"""The reverse sweep shared by every gradient transform (classic AD, Aδ).

`sweep` walks a graph once in reverse topological order (iterative; shared nodes once),
skips nodes no parameter reaches, keeps zeros symbolic (`None`) and asks a rule table keyed
by `Op` for each node's contribution to its sources. A rule may also route adjoint to nodes
further down (`SweepContext.contribute`): Aδ's Boolean rule sends a select's jump to the one
clause that flipped.

`gradient_graph` wraps one sweep into a graph whose outputs are the per-sample adjoint
densities of every parameter component, seeded by one cotangent INPUT per output. Backends sum
those densities over the grid (`graph.record.sums`), so one evaluation gives the whole
vector-Jacobian product: cost O(1) in the number of parameters. Which parameter component
each output is the adjoint of is data too (`graph.record.gradient.wrt`); the output names
"grad:<name>:<i>" are labels for people.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TypeVar

from dirax.analysis import Dependence, analyze, stencil_radius
from dirax.ir.flip_free import FlipFree
from dirax.ir.graph import Gradient, Graph, GraphRecord, ParamComponent, Sums, copy_into
from dirax.ir.node import GraphBuilder, Node
from dirax.ir.ops import Op


@dataclass
class SweepContext:
    """What a rule may use: the builder, the forward nodes (rebuilt) and the analyses."""

    b: GraphBuilder
    graph: Graph
    new: dict[int, Node]
    dep: Dependence
    extra: dict[int, Node] = field(default_factory=dict)  # adjoint routed past the sources

    def of(self, node: Node) -> Node:
        return self.new[node.id]

    def before(self, node: Node) -> None:
        """Called for every node as the sweep reaches it, before its adjoint is read."""

    def contribute(self, node: Node, adj: Node) -> None:
        """Add `adj` to the adjoint of `node`, which must come before the current node."""
        self.extra[node.id] = self.add(self.extra[node.id], adj) if node.id in self.extra else adj

    # small builders so rules read like their math
    def add(self, x: Node, y: Node) -> Node:
        return self.b.node(Op.ADD, x, y)

    def sub(self, x: Node, y: Node) -> Node:
        return self.b.node(Op.SUB, x, y)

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


# A rule gets (context, forward node, its adjoint) and returns one adjoint (or None) per source;
# a table of rules is typed by the context its sweep passes them (Aδ's rules read AdeltaContext).
ContextT = TypeVar("ContextT", bound=SweepContext)
Rule = Callable[[ContextT, Node, Node], tuple[Node | None, ...]]


def sweep(
    ctx: ContextT, rules: dict[Op, Rule[ContextT]], seeds: dict[int, Node]
) -> dict[tuple[str, int], Node]:
    """Adjoint of every PARAM leaf reached from `seeds` (forward node id -> seed adjoint)."""
    graph, dep = ctx.graph, ctx.dep
    adjoint: dict[int, Node] = dict(seeds)
    found: dict[tuple[str, int], Node] = {}
    for node in reversed(graph.nodes):
        ctx.before(node)
        adj = adjoint.get(node.id)
        routed = ctx.extra.pop(node.id, None)
        if routed is not None:
            adj = ctx.add(adj, routed) if adj is not None else routed
        if adj is None:
            continue
        if node.op is Op.PARAM:
            found[node.arg] = adj
            continue
        if not node.src:
            continue
        contributions = rules[node.op](ctx, node, adj)
        for s, c in zip(node.src, contributions, strict=True):
            if c is None or not dep.params[s.id]:
                continue
            adjoint[s.id] = ctx.add(adjoint[s.id], c) if s.id in adjoint else c
    return found


def cotangent_seeds(b: GraphBuilder, graph: Graph, dep: Dependence):
    """One INPUT "cot:<i>" per output; seeds for the outputs that depend on a parameter."""
    names = tuple(f"cot:{i}" for i in range(len(graph.outputs)))
    seeds: dict[int, Node] = {}
    for out, name in zip(graph.outputs, names, strict=True):
        if dep.params[out.id]:
            leaf = b.leaf(Op.INPUT, name)
            seeds[out.id] = b.node(Op.ADD, seeds[out.id], leaf) if out.id in seeds else leaf
    return names, seeds


def param_components(graph: Graph) -> list[ParamComponent]:
    return [ParamComponent(spec.name, i) for spec in graph.params for i in range(spec.size)]


def gradient_label(component: ParamComponent) -> str:
    """The output name of the adjoint of `component` (a label; code reads `Gradient.wrt`)."""
    return f"grad:{component.param}:{component.index}"


def summed_graph(
    graph: Graph,
    name: str,
    b: GraphBuilder,
    grads: dict[tuple[str, int], Node],
    inputs,
    pad,
    dirac: tuple[tuple[str, int], ...] = (),  # (param, index) pairs, as ParamComponent
    flip_free: FlipFree | None = None,
) -> Graph:
    """A graph whose outputs, one per parameter component ("grad:<name>:<i>"), are adjoint
    densities the backend sums; `dirac` and `flip_free` as for `Gradient` and `GraphRecord`."""
    comps = param_components(graph)
    outputs = tuple(grads.get(c) or b.const(0.0) for c in comps)
    record = GraphRecord(
        sums=Sums(tuple(range(len(outputs))), tuple(pad)),
        gradient=Gradient(tuple(comps), tuple(ParamComponent(*c) for c in dirac)),
        flip_free=flip_free,
    )
    labels = tuple(gradient_label(c) for c in comps)
    return Graph(name, outputs, graph.axes, graph.params, labels, inputs=inputs, record=record)


def gradient_graph(
    graph: Graph, rules: dict[Op, Rule], name: str, context: type[SweepContext] = SweepContext
) -> Graph:
    """The graph of per-sample parameter adjoint densities, for cotangents "cot:<i>"."""
    b = GraphBuilder()
    dep = analyze(graph)
    ctx = context(b, graph, copy_into(b, graph), dep)
    names, seeds = cotangent_seeds(b, graph, dep)
    grads = sweep(ctx, rules, {k: v for k, v in seeds.items()})
    return summed_graph(graph, name, b, grads, names, stencil_radius(graph))


def field_outputs(graph: Graph, indices: list[int] | None = None) -> Graph:
    """The same gradient graph with the chosen outputs returned per sample instead of summed
    (a gradient *map*); `indices` None keeps every output."""
    keep = list(range(len(graph.outputs))) if indices is None else list(indices)
    gradient = graph.record.gradient
    if gradient is not None:
        gradient = replace(gradient, wrt=tuple(gradient.wrt[i] for i in keep))
    return Graph(
        f"{graph.name}.fields",
        tuple(graph.outputs[i] for i in keep),
        graph.axes,
        graph.params,
        tuple(graph.output_names[i] for i in keep),
        inputs=graph.inputs,
        # the flip-free record (ir.flip_free) describes the sums, not the densities
        record=replace(graph.record, sums=None, gradient=gradient, flip_free=None),
    )
