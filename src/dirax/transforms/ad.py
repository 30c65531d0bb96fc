"""Classic reverse-mode AD as an IR -> IR transform: the baseline gradient.

One rule per op, each with the identity it implements. Jumps (floor, sign, comparisons and
the condition of select) get no gradient, as in every AD system; that zero through
discontinuities is exactly what Aδ improves on. The rule table must cover every op: a test
checks it.
"""

from __future__ import annotations

from dirax.analysis import analyze, stencil_radius
from dirax.ir.graph import Graph, copy_into, topo_order
from dirax.ir.node import GraphBuilder, Node
from dirax.ir.ops import COMPARISON, LEAF, LOGIC, Op
from dirax.ir.verify import verify
from dirax.transforms.raymarch import live_loops, loop_ad, mask_invalid, with_loop_nodes
from dirax.transforms.reverse import SweepContext, cotangent_seeds, gradient_graph, summed_graph


def _no_gradient(ctx, node, adj):
    # jumps and booleans: zero almost everywhere
    return (None,) * len(node.src)


# d(-x) = -dx
def _neg(ctx, node, adj):
    return (ctx.neg(adj),)


# d(x + y) = dx + dy
def _add(ctx, node, adj):
    return (adj, adj)


# d(x - y) = dx - dy
def _sub(ctx, node, adj):
    return (adj, ctx.neg(adj))


# d(x y) = y dx + x dy
def _mul(ctx, node, adj):
    x, y = (ctx.of(s) for s in node.src)
    return (ctx.mul(adj, y), ctx.mul(adj, x))


# d(x / y) = dx / y - (x / y) dy / y
def _div(ctx, node, adj):
    y = ctx.of(node.src[1])
    g = ctx.div(adj, y)
    return (g, ctx.neg(ctx.mul(g, ctx.of(node))))


# d(x^y) = y x^(y-1) dx + log(x) x^y dy
def _pow(ctx, node, adj):
    x, y = (ctx.of(s) for s in node.src)
    b = ctx.b
    dx = ctx.mul(adj, ctx.mul(y, b.node(Op.POW, x, b.node(Op.SUB, y, ctx.const(1.0)))))
    dy = ctx.mul(adj, ctx.mul(b.node(Op.LOG, x), ctx.of(node)))
    return (dx, dy)


# d sqrt(x) = dx / (2 sqrt(x))
def _sqrt(ctx, node, adj):
    return (ctx.div(ctx.mul(adj, ctx.const(0.5)), ctx.of(node)),)


# d exp(x) = exp(x) dx
def _exp(ctx, node, adj):
    return (ctx.mul(adj, ctx.of(node)),)


# d log(x) = dx / x
def _log(ctx, node, adj):
    return (ctx.div(adj, ctx.of(node.src[0])),)


# d sin(x) = cos(x) dx
def _sin(ctx, node, adj):
    return (ctx.mul(adj, ctx.b.node(Op.COS, ctx.of(node.src[0]))),)


# d cos(x) = -sin(x) dx
def _cos(ctx, node, adj):
    return (ctx.neg(ctx.mul(adj, ctx.b.node(Op.SIN, ctx.of(node.src[0])))),)


# d tan(x) = (1 + tan(x)^2) dx
def _tan(ctx, node, adj):
    t = ctx.of(node)
    return (ctx.mul(adj, ctx.add(ctx.const(1.0), ctx.mul(t, t))),)


# d erf(x) = (2 / sqrt(pi)) exp(-x^2) dx
def _erf(ctx, node, adj):
    x = ctx.of(node.src[0])
    bell = ctx.b.node(Op.EXP, ctx.neg(ctx.mul(x, x)))
    return (ctx.mul(adj, ctx.mul(ctx.const(1.1283791670955126), bell)),)


# d atan2(y, x) = (x dy - y dx) / (x^2 + y^2)
def _atan2(ctx, node, adj):
    y, x = (ctx.of(s) for s in node.src)
    g = ctx.div(adj, ctx.add(ctx.mul(x, x), ctx.mul(y, y)))
    return (ctx.mul(g, x), ctx.neg(ctx.mul(g, y)))


# d min(x, y) = dx where x <= y else dy   (ties go to the first operand)
def _min(ctx, node, adj):
    x, y = (ctx.of(s) for s in node.src)
    take_x = ctx.b.node(Op.LE, x, y)
    zero = ctx.const(0.0)
    return (ctx.where(take_x, adj, zero), ctx.where(take_x, zero, adj))


# d max(x, y) = dx where x >= y else dy
def _max(ctx, node, adj):
    x, y = (ctx.of(s) for s in node.src)
    take_x = ctx.b.node(Op.GE, x, y)
    zero = ctx.const(0.0)
    return (ctx.where(take_x, adj, zero), ctx.where(take_x, zero, adj))


# d |x| = sign(x) dx
def _abs(ctx, node, adj):
    return (ctx.mul(adj, ctx.b.node(Op.SIGN, ctx.of(node.src[0]))),)


# d fract(x) = dx almost everywhere (the jumps at integers get nothing)
def _fract(ctx, node, adj):
    return (adj,)


# d mod(a, b) = da - floor(a / b) db almost everywhere
def _mod(ctx, node, adj):
    a, bb = (ctx.of(s) for s in node.src)
    q = ctx.b.node(Op.FLOOR, ctx.div(a, bb))
    return (adj, ctx.neg(ctx.mul(adj, q)))


# d select(c, x, y) = select(c, dx, dy); the condition gets nothing
def _select(ctx, node, adj):
    c = ctx.of(node.src[0])
    zero = ctx.const(0.0)
    return (None, ctx.where(c, adj, zero), ctx.where(c, zero, adj))


# value at the neighbour i + k: its adjoint flows back from i - k (the transpose of a shift)
def _neighbor(ctx, node, adj):
    axis, offset = node.arg
    return (ctx.b.node(Op.NEIGHBOR, adj, arg=(axis, -offset)),)


VJP_RULES = {
    Op.NEG: _neg,
    Op.ADD: _add,
    Op.SUB: _sub,
    Op.MUL: _mul,
    Op.DIV: _div,
    Op.POW: _pow,
    Op.SQRT: _sqrt,
    Op.EXP: _exp,
    Op.LOG: _log,
    Op.SIN: _sin,
    Op.COS: _cos,
    Op.TAN: _tan,
    Op.ATAN2: _atan2,
    Op.ERF: _erf,
    Op.MIN: _min,
    Op.MAX: _max,
    Op.ABS: _abs,
    Op.FLOOR: _no_gradient,
    Op.SIGN: _no_gradient,
    Op.FRACT: _fract,
    Op.MOD: _mod,
    Op.SELECT: _select,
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
    ctx = _SameNodes(b, None, {}, None)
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
