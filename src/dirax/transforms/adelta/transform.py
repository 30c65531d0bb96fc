"""The Aδ transform: gradients that see discontinuities, as one IR -> IR pass (ch. 2 §2.5).

For every sampling axis a and side s in {-1, +1} the reverse sweep is instantiated once with
the Aδ rules, reading the neighbour at offset s along a (2m instantiations for m axes; the
forward values are shared, neighbours are NEIGHBOR reads of them). Per instantiation:

1. a half kernel that sees more than one visible flip of an H node with continuous argument
   contributes nothing (nullification, §2.5);
2. the two halves of an axis are averaged: U[-Δx, 0] and U[0, Δx] (§2.5);
3. per sample, the axis whose discontinuity is most perpendicular, i.e. with the largest
   |Δg| among its flips, is kept (§2.5.1; ties go to the later axis, an axis that saw nothing
   loses, and axis 0 is kept when no axis saw anything).

Parameters that no discontinuity depends on (non-Dirac) get plain AD, in the same graph.

Where no routed condition flips along any half kernel, the result is the plain AD density
(when no other rule read a neighbour); the graph is then built with that twin in
`record.flip_free` (`ir.flip_free`), so the JAX backend evaluates the full graph only at the
samples near edges.

Ray-marching loops (`MarchLoop` records, ir.regions) are not differentiated through their
iterations: every sweep cuts at the loop outputs, AD runs at the last iterate, and the geometry
discontinuities get the implicit-function-theorem rule of `adelta.raymarch` (Eqs. 3.6 / 3.10).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from dirax.analysis import analyze, dirac_params, stencil_radius
from dirax.ir.flip_free import FlipFree
from dirax.ir.graph import Gradient, Graph, GraphRecord, Sums, copy_into
from dirax.ir.node import GraphBuilder, Node
from dirax.ir.ops import Op
from dirax.ir.verify import verify
from dirax.transforms.ad import VJP_RULES
from dirax.transforms.adelta.assignment import check_assignment
from dirax.transforms.adelta.raymarch import (
    loop_dependence,
    loop_gates,
    loop_seeds,
    read_back,
    select_gates,
)
from dirax.transforms.adelta.rules import ADELTA_RULES, NOTHING_SAMPLED, AdeltaContext
from dirax.transforms.raymarch import (
    INVALID_RADIUS,
    LoopCut,
    continuous,
    cutting,
    live_loops,
    loop_ad,
    mask_invalid,
    merge,
    output_ids,
    with_loop_nodes,
)
from dirax.transforms.reverse import (
    SweepContext,
    cotangent_seeds,
    gradient_label,
    param_components,
    summed_graph,
    sweep,
)


@dataclass(frozen=True)
class AdeltaOptions:
    """Choices the dissertation leaves open (spec §14), with its defaults."""

    product_rule: str = "symmetric"  # Table 2.2; "biased" applies Eq. 2.12 to every product
    nullify: bool = True  # zero a half kernel that sees more than one discontinuity
    axes: tuple[int, ...] | None = None  # sampling axes to use (None: all of the program's)
    emit_axis_choice: bool = False  # add an output "axis_choice": the axis kept per sample
    # "average": each edge's jump half to each of the two samples around it (§2.5); "root":
    # to the pixels the edge crosses, by its secant root (adelta.assignment)
    assignment: str = "average"

    def __post_init__(self):
        check_assignment(self.assignment)
        if self.product_rule not in ("symmetric", "biased"):
            raise ValueError(f"product_rule is 'symmetric' or 'biased', got {self.product_rule!r}")


@dataclass
class _Half:
    grads: dict[tuple[str, int], Node]
    count: Node
    smallest: Node


def adelta_transform(graph: Graph, options: AdeltaOptions = AdeltaOptions()) -> Graph:
    """The Aδ gradient graph of `graph`: same interface as transforms.ad.ad_transform."""
    b = GraphBuilder()
    loops = live_loops(graph)
    full = with_loop_nodes(graph, loops)  # the graph plus the nodes its loop records name
    dep = analyze(full)
    new = copy_into(b, full)
    names, seeds = cotangent_seeds(b, graph, dep)
    plain = SweepContext(b, full, new, dep)
    # non-Dirac parameters: plain AD (at the last iterate of each loop)
    grads = loop_ad(plain, loops, VJP_RULES, seeds) if loops else sweep(plain, VJP_RULES, seeds)
    dirac = sorted(dirac_params(graph, dep))
    deps = loop_dependence(full, loops) if loops else {}
    cots = [(o, b.leaf(Op.INPUT, n)) for o, n in zip(graph.outputs, names, strict=True)]
    axes = options.axes if options.axes is not None else tuple(range(len(graph.axes)))
    ad_grads = dict(grads)
    contexts: list[AdeltaContext] = []
    if dirac and axes:
        per_axis, per_axis_contexts = [], []
        for axis in axes:
            halves = []
            for side in (-1, 1):
                ctx = AdeltaContext(
                    b,
                    full,
                    new,
                    dep,
                    axis=axis,
                    offset=side,
                    product_rule=options.product_rule,
                    assignment=options.assignment,
                )
                contexts.append(ctx)
                found = _instantiate(ctx, loops, seeds, deps, cots)
                count, smallest = ctx.summary()
                halves.append(_Half(found, count, smallest))
            per_axis.append(_combine_halves(b, halves, dirac, options.nullify))
            per_axis_contexts.append(list(zip(contexts[-2:], halves, strict=True)))
        chosen_grads, chosen = _choose_axis(b, per_axis, dirac, axes)
        if options.assignment == "root" and len(axes) > 1 and not loops:
            plain_again = SweepContext(b, full, new, dep)
            extra = _edges_off_the_kept_axis(
                plain_again, per_axis_contexts, axes, chosen, options.nullify
            )
            merge(chosen_grads, {c: g for c, g in extra.items() if c in chosen_grads}, b)
        grads.update(chosen_grads)
    else:
        chosen = b.const(float(axes[0]) if axes else 0.0)
    grads = mask_invalid(b, new, loops, grads, len(graph.axes), INVALID_RADIUS)
    name, pad = f"{graph.name}.adelta", stencil_radius(graph)
    flip_free = None
    if not options.emit_axis_choice and _twin_is_exact(graph, loops, contexts):
        flip_free = _flip_free(graph, b, ad_grads, names, name, pad, contexts)
    out = summed_graph(graph, name, b, grads, names, pad, tuple(dirac), flip_free)
    if options.emit_axis_choice:  # a field output, not summed, and no parameter's adjoint
        gradient = out.record.gradient
        assert gradient is not None, "summed_graph records its gradient outputs"
        out = Graph(
            out.name,
            (*out.outputs, chosen),
            out.axes,
            out.params,
            (*out.output_names, "axis_choice"),
            inputs=out.inputs,
            record=replace(out.record, gradient=replace(gradient, wrt=(*gradient.wrt, None))),
        )
    return verify(out)


def _twin_is_exact(graph: Graph, loops, contexts) -> bool:
    """Whether the flip-free twin equals the Aδ densities wherever no routed condition flips.
    A program that reads neighbours itself moves adjoints between samples (the NEIGHBOR
    rule), so a jump weight could land on an unflagged sample: no twin for it; nor when a
    rule read a neighbour (averaged product, secant) or a loop rule ran."""
    own_stencil = any(stencil_radius(graph))
    return bool(
        contexts
        and not loops
        and not own_stencil
        and not any(c.neighbour_rule_used for c in contexts)
    )


def _flip_free(graph: Graph, b: GraphBuilder, ad_grads, names, name, pad, contexts) -> FlipFree:
    """The record of `ir.flip_free`: the AD densities where no half kernel sees a routed
    condition flip (the only samples where the Aδ densities differ from them), 0 elsewhere,
    and the flag field."""
    seen = _flagged(b, contexts)
    zero = b.const(0.0)
    comps = param_components(graph)
    outputs = [b.node(Op.SELECT, seen, zero, ad_grads.get(c, zero)) for c in comps]
    flag = b.node(Op.SELECT, seen, b.const(1.0), zero)
    record = GraphRecord(
        sums=Sums(tuple(range(len(outputs))), tuple(pad)),
        gradient=Gradient((*comps, None)),
    )
    masked = Graph(
        f"{name}.flip_free",
        (*outputs, flag),
        graph.axes,
        graph.params,
        (*(gradient_label(c) for c in comps), "flagged"),
        inputs=names,
        record=record,
    )
    return FlipFree(verify(masked))


# Conditions packed per float code: sums of distinct powers of two below 2^24 are exact in
# float32, so two codes are equal iff every packed condition is.
CODE_BITS = 24


def _flagged(b: GraphBuilder, contexts) -> Node:
    """True where some routed condition differs between a sample and the neighbour of a half
    kernel that routes conditions.

    code = sum_i [c_i] 2^i, and c_i(x) != c_i(x + o) for some i  <=>  code(x) != code(x + o).
    Each half kernel then reads one neighbour per 24 conditions instead of one per condition
    (on the 10-ring program: 4 shifted fields instead of 40, each of which XLA recomputed).
    A condition routed by only some half kernels is compared along all of them: that flags a
    superset, which is safe (the full graph is exact everywhere).
    """
    conditions = list({c.id: c for ctx in contexts for c in ctx.routed_conditions}.values())
    offsets = dict.fromkeys((ctx.axis, ctx.offset) for ctx in contexts if ctx.routed_conditions)
    zero = b.const(0.0)
    seen = b.const(False)
    for start in range(0, len(conditions), CODE_BITS):
        code = zero
        for bit, cond in enumerate(conditions[start : start + CODE_BITS]):
            code = b.node(Op.ADD, code, b.node(Op.SELECT, cond, b.const(2.0**bit), zero))
        for axis, offset in offsets:
            shifted = b.node(Op.NEIGHBOR, code, arg=(axis, offset))
            seen = b.node(Op.OR, seen, b.node(Op.NE, code, shifted))
    return seen


def _instantiate(ctx: AdeltaContext, loops, seeds, deps, cots) -> dict:
    """One half kernel's parameter adjoints: the Aδ sweep, then (with loops) the loop rule's
    Dirac seeds and the AD at the last iterate, in plain sweeps."""
    if not loops:
        return sweep(ctx, ADELTA_RULES, seeds)
    gates = loop_gates(ctx, loops)
    ctx.loop_gates = select_gates(ctx, deps, gates)
    state = LoopCut(output_ids(loops))
    found = sweep(ctx, cutting(ADELTA_RULES, state), seeds)
    here, there = loop_seeds(ctx, loops, gates, deps, cots)
    merge(found, continuous(ctx, loops, VJP_RULES, state.adj, here), ctx.b)
    if there:
        merge(found, read_back(ctx, continuous(ctx, loops, VJP_RULES, {}, there)), ctx.b)
    return found


def _combine_halves(b: GraphBuilder, halves: list[_Half], dirac, nullify: bool):
    """Average the two half kernels of one axis; return (grads, smallest |Δg| seen)."""
    zero, half = b.const(0.0), b.const(0.5)
    kept = []
    for h in halves:
        keep = b.node(Op.LE, h.count, b.const(1.0)) if nullify else b.const(True)
        kept.append({c: b.node(Op.SELECT, keep, h.grads[c], zero) for c in dirac if c in h.grads})
    grads = {}
    for c in dirac:
        parts = [k[c] for k in kept if c in k]
        if parts:
            total = parts[0] if len(parts) == 1 else b.node(Op.ADD, parts[0], parts[1])
            grads[c] = b.node(Op.MUL, half, total)
    smallest = b.node(Op.MIN, halves[0].smallest, halves[1].smallest)
    return grads, smallest


def _edges_off_the_kept_axis(plain: SweepContext, per_axis_contexts, axes, chosen, nullify):
    """Root assignment: the Dirac terms of clauses that flipped along an axis b the sample
    did not keep, and not along the axis it kept (a rectangle's corner: the kept axis holds
    the other edge), as plain AD of g from the adjoint their jump gave the clause.

    Under root each pixel's share of an edge is its own (adelta.assignment), so a clause
    dropped with its axis is lost, where the averaging's neighbour would still have kept
    half of it. A clause seen along both axes is kept once, on the chosen axis."""
    b = plain.b
    seen: list[dict[int, Node]] = []  # per axis: clause id -> flipped (and visible) here
    for pairs in per_axis_contexts:
        flags: dict[int, Node] = {}
        for ctx, _ in pairs:
            for key, flip in ctx.flips.items():
                visible = flip.visible[0]
                for v in flip.visible[1:]:
                    visible = b.node(Op.OR, visible, v)
                here = b.node(Op.AND, flip.flipped, visible)
                flags[key] = b.node(Op.OR, flags[key], here) if key in flags else here
        seen.append(flags)
    half, zero = b.const(0.5), b.const(0.0)
    seeds: dict[int, Node] = {}
    for i, (axis, pairs) in enumerate(zip(axes, per_axis_contexts, strict=True)):
        not_kept = b.node(Op.NE, chosen, b.const(float(axis)))
        for ctx, h in pairs:
            keep = b.node(Op.LE, h.count, b.const(1.0)) if nullify else b.const(True)
            for clause, signed in ctx.injected:
                on_kept = b.const(False)
                for j, other in enumerate(axes):
                    flag = seen[j].get(clause.id) if j != i else None
                    if flag is not None:
                        kept_other = b.node(Op.EQ, chosen, b.const(float(other)))
                        on_kept = b.node(Op.OR, on_kept, b.node(Op.AND, kept_other, flag))
                take = b.node(Op.AND, b.node(Op.AND, not_kept, b.node(Op.NOT, on_kept)), keep)
                adj = b.node(Op.SELECT, take, b.node(Op.MUL, half, signed), zero)
                _seed_sources(plain, seeds, ctx, clause, adj)
    return sweep(plain, VJP_RULES, seeds) if seeds else {}


def _seed_sources(plain: SweepContext, seeds: dict[int, Node], ctx, clause: Node, adj: Node):
    """H(g), g = a - b: the clause's adjoint goes on to a and b (rules._greater, _less)."""
    parts = ADELTA_RULES[clause.op](ctx, clause, adj)
    for src, part in zip(clause.src, parts, strict=True):
        if part is not None and plain.dep.params[src.id]:
            seeds[src.id] = plain.add(seeds[src.id], part) if src.id in seeds else part


def _choose_axis(b: GraphBuilder, per_axis, dirac, axes):
    """Per sample, the gradient of the axis with the largest |Δg| among those that saw a flip,
    and the index of that axis (a float field)."""
    best_grads, best_d = per_axis[0]
    best_grads = dict(best_grads)
    best_axis = b.const(float(axes[0]))
    big = b.const(NOTHING_SAMPLED)
    for axis, (grads, d) in zip(axes[1:], per_axis[1:], strict=True):
        saw = b.node(Op.LT, d, big)
        best_saw_nothing = b.node(Op.GE, best_d, big)
        take = b.node(Op.AND, saw, b.node(Op.OR, best_saw_nothing, b.node(Op.GE, d, best_d)))
        zero = b.const(0.0)
        for c in dirac:
            new, old = grads.get(c, zero), best_grads.get(c, zero)
            best_grads[c] = b.node(Op.SELECT, take, new, old)
        best_d = b.node(Op.SELECT, take, d, best_d)
        best_axis = b.node(Op.SELECT, take, b.const(float(axis)), best_axis)
    return best_grads, best_axis
