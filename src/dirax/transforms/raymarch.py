"""Reverse sweeps that know about ray-marching loops (dissertation §3.1): no loop is
differentiated, only the SDF at the last iterate.

Used by `transforms.ad` and `transforms.adelta` when a graph carries `MarchLoop` records
(`ir.regions`). Three things change against a plain sweep:

1. The loop's outputs (t, hit, normal, label) are *cut*: the sweep records the adjoint that
   reaches them and does not pass it on to their sources, so the unrolled iterations never get
   an adjoint (no tape through the loop; memory does not grow with the step count).
2. Their continuous derivative is AD at the last iterate. The normal and the label are
   functions of p = o + t d: plain AD carries their adjoint down to o, d, the parameters and t
   (phase 1). t itself is defined by f(o + t d, theta) = 0, so by the implicit function theorem
       dt/dtheta = -(df/dtheta at fixed t) / (df/dt),
   i.e. an adjoint t_bar at t becomes the adjoint -t_bar / (df0/dt) of f0, which plain AD then
   carries to the parameters, with t held fixed (phase 2). Aδ adds its Dirac seeds of f0 and f1
   (Eqs. 3.6 / 3.10, `adelta.raymarch`) to the same phase-2 sweep.
3. Samples where the march was invalid (NaN SDF, zero-length direction), and their neighbours
   up to the stencil of the rule, get a zero gradient density: their partial derivatives may be
   NaN and 0 * NaN is NaN.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from dirax.ir.graph import Graph
from dirax.ir.node import GraphBuilder, Node
from dirax.ir.ops import Op
from dirax.ir.regions import MarchLoop, march_loops
from dirax.transforms.reverse import Rule, SweepContext, sweep

TINY = 1e-8  # |df/dt| below this: the ray runs along the surface, no finite dt/dtheta
INVALID_RADIUS = 2  # neighbour reads of the Aδ loop rule reach this far along each axis


@dataclass
class LoopCut:
    """The nodes a sweep stops at, and the summed adjoint that reached each of them."""

    cut: frozenset[int]
    adj: dict[int, Node] = field(default_factory=dict)


def cutting(rules: dict[Op, Rule], state: LoopCut) -> dict[Op, Rule]:
    """`rules`, except that a node in `state.cut` keeps its adjoint instead of passing it on."""

    def wrap(rule: Rule) -> Rule:
        def cut_or_rule(ctx, node, adj):
            if node.id in state.cut:
                seen = state.adj.get(node.id)
                state.adj[node.id] = adj if seen is None else ctx.add(seen, adj)
                return (None,) * len(node.src)
            return rule(ctx, node, adj)

        return cut_or_rule

    return {op: wrap(rule) for op, rule in rules.items()}


def live_loops(graph: Graph) -> tuple[MarchLoop, ...]:
    """The loop records of `graph` that its outputs read. A record none of whose outputs is in
    the graph does not matter (the program ignores that loop)."""
    loops = march_loops(graph)
    if not loops:
        return ()
    present = {n.id: n for n in graph.nodes}
    return tuple(loop for loop in loops if any(present.get(u.id) is u for u in loop.outputs))


def with_loop_nodes(graph: Graph, loops: tuple[MarchLoop, ...]) -> Graph:
    """`graph` with every node of the loop records `loops` among the roots, so that copying
    and analysing it covers them (not a program: some of the extra roots are bools)."""
    if not loops:
        return graph
    extra = tuple(n for loop in loops for n in loop.nodes())
    roots = (*graph.outputs, *extra)
    return Graph(graph.name, roots, graph.axes, graph.params, record=graph.record)


def output_ids(loops: tuple[MarchLoop, ...]) -> frozenset[int]:
    return frozenset(u.id for loop in loops for u in loop.outputs)


def merge(into: dict, more: dict, b: GraphBuilder) -> dict:
    """Add the parameter adjoints of `more` to those of `into` (in place; returns `into`)."""
    for key, value in more.items():
        into[key] = b.node(Op.ADD, into[key], value) if key in into else value
    return into


def continuous(
    ctx: SweepContext,
    loops: tuple[MarchLoop, ...],
    vjp_rules: dict[Op, Rule],
    out_adj: dict[int, Node],
    f_seeds: dict[int, Node] | None = None,
) -> dict:
    """Parameter adjoints of the loop outputs' adjoints `out_adj` by AD at the last iterate
    (phases 1 and 2 of the module docstring), plus `f_seeds` (adjoints of f0 / f1 nodes)."""
    b = ctx.b
    plain = SweepContext(b, ctx.graph, ctx.new, ctx.dep)
    stop = frozenset(n.id for loop in loops for n in (loop.t, loop.hit))
    seeds1 = {
        u.id: out_adj[u.id]
        for loop in loops
        for u in loop.outputs
        if u.id in out_adj and u.id not in stop
    }
    phase1 = LoopCut(stop)
    found = sweep(plain, cutting(vjp_rules, phase1), seeds1) if seeds1 else {}
    seeds2 = dict(f_seeds or {})
    zero = b.const(0.0)
    for loop in loops:
        t_bar = [a for a in (out_adj.get(loop.t.id), phase1.adj.get(loop.t.id)) if a is not None]
        if not t_bar:
            continue
        total = t_bar[0] if len(t_bar) == 1 else b.node(Op.ADD, *t_bar)
        # dt/dtheta = -(df0/dtheta) / (df0/dt): t_bar becomes the adjoint -t_bar / gd0 of f0
        gd0 = ctx.of(loop.gd0)
        ok = b.node(Op.GT, b.node(Op.ABS, gd0), b.const(TINY))
        safe = b.node(Op.SELECT, ok, gd0, b.const(1.0))
        seed = b.node(Op.SELECT, ok, b.node(Op.NEG, b.node(Op.DIV, total, safe)), zero)
        merge(seeds2, {loop.f0.id: seed}, b)
    if seeds2:
        phase2 = LoopCut(output_ids(loops))
        merge(found, sweep(plain, cutting(vjp_rules, phase2), seeds2), b)
    return found


def loop_ad(ctx: SweepContext, loops, vjp_rules: dict[Op, Rule], seeds: dict[int, Node]) -> dict:
    """The plain-AD parameter adjoints of a graph with loops: cut at the loop outputs, then AD
    at the last iterate and the implicit function theorem for t."""
    state = LoopCut(output_ids(loops))
    found = sweep(ctx, cutting(vjp_rules, state), seeds)
    return merge(found, continuous(ctx, loops, vjp_rules, state.adj), ctx.b)


def mask_invalid(
    b: GraphBuilder, new: dict[int, Node], loops, grads: dict, n_axes: int, radius: int
) -> dict:
    """Zero every gradient density at samples within `radius` of an invalid march (AD reads no
    neighbour: 0; the Aδ loop rule reads INVALID_RADIUS along each axis)."""
    if not loops:
        return grads
    invalid = (new[loop.invalid.id] for loop in loops)
    bad = next(invalid)  # loops is not empty
    for here in invalid:
        bad = b.node(Op.OR, bad, here)
    near = bad
    for axis in range(n_axes):
        for offset in range(1, radius + 1):
            for sign in (-1, 1):
                near = b.node(Op.OR, near, b.node(Op.NEIGHBOR, bad, arg=(axis, sign * offset)))
    zero = b.const(0.0)
    return {key: b.node(Op.SELECT, near, zero, g) for key, g in grads.items()}


__all__ = [
    "LoopCut",
    "continuous",
    "cutting",
    "loop_ad",
    "mask_invalid",
    "merge",
    "live_loops",
    "with_loop_nodes",
]
