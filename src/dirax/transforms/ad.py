"""Classic reverse-mode AD as an IR -> IR transform: the baseline gradient.

Every op with a local derivative gets adjoint·∂, its partials read from the one derivative
table (`transforms.partials`, shared with Aδ, each entry under the identity it implements);
the neighbour read gets the transposed shift. Jumps (floor, sign, comparisons and the
condition of select) get no gradient, as in every AD system; that zero through
discontinuities is exactly what Aδ improves on. The rule table must cover every op: a test
checks it.
"""

from __future__ import annotations

from dirax.analysis import Dependence, analyze, stencil_radius
from dirax.ir.graph import Graph, copy_into, topo_order
from dirax.ir.node import GraphBuilder, Node
from dirax.ir.ops import COMPARISON, LEAF, LOGIC, Op
from dirax.ir.verify import verify
from dirax.transforms.partials import PARTIALS
from dirax.transforms.raymarch import live_loops, loop_ad, mask_invalid, with_loop_nodes
from dirax.transforms.reverse import SweepContext, cotangent_seeds, gradient_graph, summed_graph


def _no_gradient(ctx, node, adj):
    # comparisons and logic: bool-valued, zero almost everywhere
    return (None,) * len(node.src)


# d f(x_1, ..., x_n) = sum_i ∂f/∂x_i dx_i, so x̄_i += f̄ ∂f/∂x_i (the partials table)
def _chain_rule(ctx, node, adj):
    args = tuple(ctx.of(s) for s in node.src)
    partials = PARTIALS[node.op](ctx.b, args, ctx.of(node))
    return tuple(None if p is None else p.times(ctx.b, adj) for p in partials)


# value at the neighbour i + k: its adjoint flows back from i - k (the transpose of a shift)
def _neighbor(ctx, node, adj):
    axis, offset = node.arg
    return (ctx.b.node(Op.NEIGHBOR, adj, arg=(axis, -offset)),)


VJP_RULES = {
    **{op: _chain_rule for op in PARTIALS},
    Op.NEIGHBOR: _neighbor,
    **{op: _no_gradient for op in COMPARISON | LOGIC},
}

# Leaves have no sources, so no rule: the sweep stops there.
NO_RULE_NEEDED = LEAF
assert set(VJP_RULES) | NO_RULE_NEEDED == set(Op), "every op needs an AD rule"


def ad_transform(graph: Graph) -> Graph:
    """The classic reverse-mode gradient graph of `graph` (see transforms.reverse).

    Ray-marching loops (`dx.raymarch`) are not differentiated through their iterations: AD
    runs at the last iterate, t by the implicit function theorem (transforms.raymarch)."""
    loops = live_loops(graph)
    if not loops:
        return verify(gradient_graph(graph, VJP_RULES, f"{graph.name}.ad", SweepContext))
    b = GraphBuilder()
    full = with_loop_nodes(graph, loops)
    dep = analyze(full)
    new = copy_into(b, full)
    names, seeds = cotangent_seeds(b, graph, dep)
    grads = loop_ad(SweepContext(b, full, new, dep), loops, VJP_RULES, seeds)
    grads = mask_invalid(b, new, loops, grads, len(graph.axes), 0)
    out = summed_graph(graph, f"{graph.name}.ad", b, grads, names, stencil_radius(graph))
    return verify(out)


class _SameNodes(SweepContext):
    """A sweep context over nodes of the builder being traced into (no copy of a graph)."""

    def of(self, node: Node) -> Node:
        return node


def node_vjp(b: GraphBuilder, output: Node, wrt: list[Node] | tuple[Node, ...]) -> list[Node]:
    """d output / d w for each node w of `wrt`, as nodes of the same builder: reverse-mode AD
    by the rules above, treating every `wrt` node as a variable (the sweep stops there; it
    does not look through it). Used at trace time, e.g. for an SDF's gradient (dsl.raymarch)."""
    order = topo_order([output])
    targets = {w.id for w in wrt}
    depends: set[int] = set()
    for node in order:
        if node.id in targets or any(s.id in depends for s in node.src):
            depends.add(node.id)
    # the expression as a graph of its own, and no analysis: the plain-AD rules read neither
    expression = Graph(f"node_vjp:{output.id}", (output,), (), ())
    ctx = _SameNodes(b, expression, {}, Dependence({}, {}, {}))
    adjoint: dict[int, Node] = {output.id: b.const(1.0)}
    for node in reversed(order):
        adj = adjoint.get(node.id)
        if adj is None or node.id in targets or not node.src:
            continue
        for s, c in zip(node.src, VJP_RULES[node.op](ctx, node, adj), strict=True):
            if c is None or s.id not in depends:
                continue
            adjoint[s.id] = b.node(Op.ADD, adjoint[s.id], c) if s.id in adjoint else c
    return [adjoint.get(w.id, b.const(0.0)) for w in wrt]
