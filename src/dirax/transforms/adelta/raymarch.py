"""Aδ's rule for ray-marching loops: geometry discontinuities by the implicit function theorem
(dissertation §3.1.2-3.1.4), on one half kernel.

Runs after the Aδ sweep of one instantiation (axis a, neighbour offset s = +-1), which has cut
the adjoint at every loop output u (t, hit, normal, label; see transforms.raymarch). A geometry
discontinuity is sampled between the current sample and its neighbour when the hit flag or any
min/max decision of the SDF at the final position differs (§3.1.4.1). It is modelled as
H(x_a - x_d): every loop output is u = select(x_a > x_d, u+, u-), so the half kernel's Dirac
term is

    theta_bar += w * (-d x_d / d theta),   w = s * sum_u u_bar (u_n - u_c) / Δx,   Δx = 1,

where s (u_n - u_c) is the value on the larger-x side minus the smaller-x side. The u are the
program's outputs that depend on the loop and u_bar their cotangents: the whole jump of the
output is the geometry's (a linearisation through the shading would be biased wherever it
uses min/max/abs, which Aδ differentiates by AD). So that no jump is counted twice, a select
whose condition depends on the loop routes no jump where the loop's discontinuity is sampled
(`select_gates`; elsewhere, e.g. a shading terminator moving with a light, it keeps the
general rule). -d x_d / d theta comes from the SDF at the last
iterate, with t held fixed, at one site. For a silhouette, the ray that hits if its point lies
within about a pixel of a crease with f1 (an outline of CSG geometry is a crease of a visible
and a hidden face, and the missing ray may pass nearer another object), else the ray that
misses, at its closest approach (a smooth silhouette: tangent there, while the hitting ray may
be far from tangent). Between two hits, the nearer hit (where one object occludes another,
the edge is the front object's outline):

- tangent ray on a C1 surface, |<n, d>| <= 0.1 (§3.1.4.2), Eq. 3.6:
      -d x_d / d theta = (d f0 / d theta) / (d f0 / d x_a)
- a crease of the sub-surfaces f0 (chosen by the branches) and f1 (the closest min/max
  decision inverted, §3.1.4.3), Eq. 3.10 as the 2x2 system
      d f_k / d theta + (d f_k / d x_a) x_d' + (d f_k / d t) t' = 0,   k = 0, 1:
      -d x_d / d theta = (g1 d f0 / d theta - g0 d f1 / d theta) / (D0 g1 - D1 g0)
  with g_k = d f_k / d t and D_k = d f_k / d x_a.

The coefficients of d f0 / d theta and d f1 / d theta become seeds of f0 and f1 for the plain
AD sweep at the last iterate (transforms.raymarch.continuous). Seeds for the neighbour's site
go to the neighbour's f (a NEIGHBOR read moves the seed there) and the parameter densities
they produce are read back at the current sample, so that every half kernel's term stays at
its own sample (nullification and the axis choice are per sample). Each sampled loop
discontinuity counts as one flip for nullification and the axis choice, with |Δg| the implicit
edge's image-space slope: |D0| (tangent) or |det / g0| (crease), both in SDF units per pixel.
"""

from __future__ import annotations

from dirax.ir.node import Node
from dirax.ir.ops import Op
from dirax.ir.regions import MarchLoop
from dirax.transforms.adelta.assignment import other_axis, silhouette_share
from dirax.transforms.adelta.rules import TINY, AdeltaContext, Flip

TANGENT_COS = 0.1  # |<n, d>| at or below this: a tangent ray (§3.1.4.2)
STEEP = 0.2  # an axis whose edge slope is below this share of all axes' slopes is not used


def _crease_det(ctx: AdeltaContext, loop: MarchLoop, read, axis: int) -> Node:
    """The determinant of Eq. 3.10's 2x2 system along `axis` at the site `read`:
    df0/daxis df1/dt - df1/daxis df0/dt."""
    return ctx.sub(
        ctx.mul(read(loop.fx0[axis]), read(loop.gd1)),
        ctx.mul(read(loop.fx1[axis]), read(loop.gd0)),
    )


def _coefficients(ctx: AdeltaContext, loop: MarchLoop, read) -> tuple[Node, Node, Node]:
    """(coefficient of df0/dtheta, of df1/dtheta, image-space slope) at the site `read`."""
    b, axis = ctx.b, ctx.axis
    zero, one = ctx.const(0.0), ctx.const(1.0)
    d0 = read(loop.fx0[axis])
    g0, g1 = read(loop.gd0), read(loop.gd1)
    tangent = b.node(Op.LE, read(loop.cos), ctx.const(TANGENT_COS))

    def big(v: Node) -> Node:
        return b.node(Op.GT, b.node(Op.ABS, v), ctx.const(TINY))

    def steep(mine: Node, per_axis: list[Node]) -> Node:
        # the edge must cross this axis at more than a grazing angle: a half kernel along an
        # axis nearly parallel to the edge (|slope| < 20% of the slopes' sum) reads a
        # near-zero denominator at a site a little off the edge, and the other axis samples
        # that edge anyway; without this, single-axis instantiations can blow up
        total = b.node(Op.ABS, per_axis[0])
        for v in per_axis[1:]:
            total = ctx.add(total, b.node(Op.ABS, v))
        return b.node(Op.GE, b.node(Op.ABS, mine), ctx.mul(ctx.const(STEEP), total))

    axes = range(len(loop.fx0))
    # Eq. 3.6: 1 / D0
    ok_t = b.node(Op.AND, big(d0), steep(d0, [read(loop.fx0[a]) for a in axes]))
    a0_tangent = ctx.where(ok_t, ctx.div(one, ctx.where(ok_t, d0, one)), zero)
    # Eq. 3.10: g1 / det and -g0 / det
    det = _crease_det(ctx, loop, read, axis)
    dets = [_crease_det(ctx, loop, read, a) for a in axes]
    ok_c = b.node(Op.AND, b.node(Op.AND, big(det), big(g0)), steep(det, dets))
    safe_det = ctx.where(ok_c, det, one)
    a0_crease = ctx.where(ok_c, ctx.div(g1, safe_det), zero)
    a1_crease = ctx.where(ok_c, ctx.neg(ctx.div(g0, safe_det)), zero)
    slope_crease = b.node(Op.ABS, ctx.div(det, ctx.where(ok_c, g0, one)))
    a0 = ctx.where(tangent, a0_tangent, a0_crease)
    a1 = ctx.where(tangent, zero, a1_crease)
    slope = ctx.where(tangent, b.node(Op.ABS, d0), slope_crease)
    return a0, a1, slope


def _near_crease(ctx: AdeltaContext, loop: MarchLoop, read) -> Node:
    """Whether the site `read` lies within about a pixel of a crease with f1: a ray that is not
    tangent, a solvable 2x2 system, and |f1| at most twice f1's change per pixel."""
    b = ctx.b
    terms = (b.node(Op.ABS, read(fx)) for fx in loop.fx1)
    per_pixel = next(terms)  # one per sampling axis: never empty
    for term in terms:
        per_pixel = ctx.add(per_pixel, term)
    close = b.node(Op.LE, b.node(Op.ABS, read(loop.f1)), ctx.mul(ctx.const(2.0), per_pixel))
    det = _crease_det(ctx, loop, read, ctx.axis)
    solvable = b.node(Op.GT, b.node(Op.ABS, det), ctx.const(TINY))
    crease = b.node(Op.GT, read(loop.cos), ctx.const(TANGENT_COS))
    return b.node(Op.AND, b.node(Op.AND, close, solvable), crease)


def loop_gates(ctx: AdeltaContext, loops: tuple[MarchLoop, ...]) -> dict[int, Node]:
    """Per loop index: where this half kernel samples the loop's geometry discontinuity (the
    hit flag differs, or both rays hit and a min/max decision of the SDF at the final
    position differs, §3.1.4.1), both samples valid. Two missing rays take their decisions at
    their closest approach: a change there is no visible edge, and counting it would read the
    background's own variation as a jump."""
    b = ctx.b
    gates = {}
    for loop in loops:
        half = ctx.const(0.5)
        hit_here, hit_there = (
            b.node(Op.GT, ctx.of(loop.hit), half),
            b.node(Op.GT, ctx.nb(loop.hit), half),
        )
        sampled = ctx.xor(hit_here, hit_there)
        both_hit = b.node(Op.AND, hit_here, hit_there)
        for decision in loop.decisions:
            changed = ctx.xor(ctx.of(decision), ctx.nb(decision))
            sampled = b.node(Op.OR, sampled, b.node(Op.AND, both_hit, changed))
        valid = b.node(Op.NOT, b.node(Op.OR, ctx.of(loop.invalid), ctx.nb(loop.invalid)))
        gates[loop.index] = b.node(Op.AND, sampled, valid)
    return gates


def loop_dependence(graph, loops: tuple[MarchLoop, ...]) -> dict[int, frozenset[int]]:
    """Per node id of `graph`: the indices of the loops whose outputs it depends on."""
    # leaves (a constant normal component or label) are shared by hash-consing: not the loop's
    owner = {u.id: loop.index for loop in loops for u in loop.outputs if u.src}
    deps: dict[int, frozenset[int]] = {}
    empty: frozenset[int] = frozenset()
    for node in graph.nodes:
        d = empty.union(*(deps[s.id] for s in node.src)) if node.src else empty
        if node.id in owner:
            d = d | {owner[node.id]}
        deps[node.id] = d
    return deps


def select_gates(ctx: AdeltaContext, deps, gates: dict[int, Node]) -> dict[int, Node]:
    """Condition id -> gate, for every select condition that depends on a loop: where the gate
    holds, the select's jump is the geometry's and is counted by the loop rule instead."""
    out: dict[int, Node] = {}
    for node in ctx.graph.nodes:
        if node.op is Op.SELECT and deps[node.src[0].id]:
            cond = node.src[0]
            indices = iter(sorted(deps[cond.id]))  # not empty: the condition depends on a loop
            gate = gates[next(indices)]
            for index in indices:
                gate = ctx.b.node(Op.OR, gate, gates[index])
            out[cond.id] = gate
    return out


def loop_seeds(
    ctx: AdeltaContext,
    loops: tuple[MarchLoop, ...],
    gates: dict[int, Node],
    deps,
    outputs: list[tuple[Node, Node]],
) -> tuple[dict[int, Node], dict[int, Node]]:
    """Seeds (forward f0 / f1 node id -> adjoint) of the Dirac terms of every loop for the
    plain-AD sweep at the last iterate: (at this sample's site, at the neighbour's site, whose
    densities the caller reads back with `read_back`). `outputs` pairs each program output
    with its cotangent. Registers each loop's flip."""
    b = ctx.b
    zero = ctx.const(0.0)
    seeds: dict[int, Node] = {}
    seeds_there: dict[int, Node] = {}
    for loop in loops:
        # the jump of every output that depends on this loop, weighted by its cotangent
        jumps = [
            ctx.mul(cot, ctx.sub(ctx.nb(out), ctx.of(out)))
            for out, cot in outputs
            if loop.index in deps[out.id]
        ]
        if not jumps:
            continue  # nothing the program outputs reads this loop
        w = jumps[0]
        for j in jumps[1:]:
            w = ctx.add(w, j)
        w = ctx.where(gates[loop.index], ctx.mul(ctx.const(float(ctx.offset)), w), zero)
        half = ctx.const(0.5)
        hit_c = b.node(Op.GT, ctx.of(loop.hit), half)
        silhouette = ctx.xor(hit_c, b.node(Op.GT, ctx.nb(loop.hit), half))
        # the Dirac term this half kernel keeps (w itself decides visibility, as for selects)
        kept = (
            ctx.mul(w, _root_factor(ctx, loop, hit_c, silhouette))
            if ctx.assignment == "root"
            else w
        )
        a0_c, a1_c, slope_c = _coefficients(ctx, loop, ctx.of)
        a0_n, a1_n, slope_n = _coefficients(ctx, loop, ctx.nb)
        # which site's SDF gives the edge (the neighbour's where `there`):
        # - a silhouette: the ray that hits if the other sub-surface f1 passes within about a
        #   pixel of its hit point (an outline of CSG geometry is a crease of a visible and a
        #   hidden face, Eq. 3.10; the missing ray may pass nearer another object); else the
        #   missing ray's closest approach (a smooth silhouette: tangent there, Eq. 3.6)
        # - an edge between two hits: the nearer hit (an occluding edge is the front surface's)
        crease_c, crease_n = _near_crease(ctx, loop, ctx.of), _near_crease(ctx, loop, ctx.nb)
        hit_here = b.node(Op.AND, silhouette, hit_c)
        hit_there = b.node(Op.AND, silhouette, b.node(Op.NOT, hit_c))
        sil_there = b.node(
            Op.OR,
            b.node(Op.AND, hit_here, b.node(Op.NOT, crease_c)),
            b.node(Op.AND, hit_there, crease_n),
        )
        nearer = b.node(Op.LT, ctx.nb(loop.t), ctx.of(loop.t))
        both = b.node(Op.AND, hit_c, b.node(Op.NOT, silhouette))
        there = b.node(Op.OR, sil_there, b.node(Op.AND, both, nearer))
        back = (ctx.axis, -ctx.offset)  # the seed for the neighbour's f, moved to it
        for f, a_c, a_n in ((loop.f0, a0_c, a0_n), (loop.f1, a1_c, a1_n)):
            here = ctx.where(there, zero, ctx.mul(kept, a_c))
            moved = b.node(Op.NEIGHBOR, ctx.where(there, ctx.mul(kept, a_n), zero), arg=back)
            for table, seed in ((seeds, here), (seeds_there, moved)):
                table[f.id] = ctx.add(table[f.id], seed) if f.id in table else seed
        slope = ctx.where(there, slope_n, slope_c)
        flip = Flip(gates[loop.index], slope)
        flip.visible.append(b.node(Op.NE, w, zero))
        ctx.flips[-1 - loop.index] = flip  # keys of comparisons are node ids >= 0
    return seeds, seeds_there


def _root_factor(ctx: AdeltaContext, loop: MarchLoop, hit_c: Node, silhouette: Node) -> Node:
    """Root-weighted assignment (adelta.assignment) of a silhouette's Dirac term: 2 F_c from
    the missing ray's closest approach; 1 (the averaging) for an edge between two hits."""

    def at_miss(node: Node) -> Node:
        return ctx.where(hit_c, ctx.nb(node), ctx.of(node))

    other = other_axis(ctx)
    slope_b = at_miss(loop.fx0[other]) if other is not None else None
    factor = silhouette_share(ctx, at_miss(loop.f0), at_miss(loop.fx0[ctx.axis]), slope_b, hit_c)
    return ctx.where(silhouette, factor, ctx.const(1.0))


def read_back(ctx: AdeltaContext, grads: dict) -> dict:
    """Parameter densities produced at the neighbour (seeds of `seeds_there`), read at the
    current sample: the density at i + s belongs to the half kernel of sample i."""
    arg = (ctx.axis, ctx.offset)
    return {k: ctx.b.node(Op.NEIGHBOR, g, arg=arg) for k, g in grads.items()}
