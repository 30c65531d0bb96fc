"""Aδ's rule table: Table 2.2 of the dissertation in reverse mode, on one half kernel.

A rule runs inside one instantiation of the reverse sweep: "current" is the sample being
differentiated, "neighbour" (`ctx.nb`) the other end of a half kernel along one sampling axis.
The local derivatives come from the derivative table AD uses too (`transforms.partials`);
the rules here are Aδ's own only where the prefilter changes something:

- select/H: the jump (l_n - r_n) / |g_n - g_c| where the condition flips (Eq. 2.11), routed
  through Boolean conditions to the first clause that flipped (§2.5.2.2);
- products: the average of the co-factor at both ends when a factor is discontinuous;
- functions of a discontinuous, axis-dependent argument: the secant slope, with the 1e-4
  safeguard (and the discontinuous floor/fract/sign/mod get it always); h'(g) otherwise;
- comparisons: pass the adjoint of g = a - b on to a and b.

Linear ops, the C0 kinks min/max/abs and neighbour reads keep AD's rule (`AS_IN_AD` says why
for each). `ADELTA_RULES` names every op: a test checks that none is missing.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from dirax.ir.node import Node
from dirax.ir.ops import LEAF, DType, Op
from dirax.transforms.ad import VJP_RULES
from dirax.transforms.adelta.assignment import comparison_share
from dirax.transforms.partials import derivatives
from dirax.transforms.reverse import Rule, SweepContext

SECANT_EPS = 1e-4  # below this |g_n - g_c| the secant falls back to the derivative (Table 2.2)
TINY = 1e-8  # guarded division: a jump over a smaller |g_n - g_c| contributes nothing
NOTHING_SAMPLED = 1e8  # the denominator of an axis on which no discontinuity was seen


@dataclass
class Flip:
    """One comparison seen by this half kernel: did it flip, by how much, was the edge visible."""

    flipped: Node
    size: Node
    visible: list[Node] = field(default_factory=list)


@dataclass
class AdeltaContext(SweepContext):
    """A sweep along `axis`, reading neighbours `offset` samples away (-1 or +1)."""

    axis: int = 0
    offset: int = 1
    product_rule: str = "symmetric"  # or "biased" (Eq. 2.12 for every product)
    assignment: str = "average"  # or "root": which pixel keeps a jump (adelta.assignment)
    flips: dict[int, Flip] = field(default_factory=dict)
    jumps: dict[int, Node] = field(default_factory=dict)  # condition id -> sum of select jumps
    # condition id -> where a ray-marching loop's own rule counts this select's jump instead
    # (adelta.raymarch.select_gates)
    loop_gates: dict[int, Node] = field(default_factory=dict)
    # the conditions whose jumps this half kernel routes: no jump exists where none of them
    # differs between a sample and its neighbour
    routed_conditions: list[Node] = field(default_factory=list)
    # a rule other than the jump's (an averaged product, a secant) read a neighbour, so this
    # half kernel differs from AD even where no condition flips
    neighbour_rule_used: bool = False
    # root assignment: (clause, the adjoint its jump weight gave it), for the jumps of edges
    # along an axis a sample did not keep (transform._edges_off_the_kept_axis)
    injected: list[tuple[Node, Node]] = field(default_factory=list)
    _nb: dict[int, Node] = field(default_factory=dict)

    def before(self, node: Node) -> None:
        # every select using this condition has been visited: route their summed jump
        jump = self.jumps.pop(node.id, None)
        if jump is not None:
            route_jump(self, node, jump)

    def nb(self, node: Node) -> Node:
        """The forward value of `node` at the neighbouring sample."""
        hit = self._nb.get(node.id)
        if hit is None:
            current = self.of(node)
            if self.dep.axes[node.id]:
                hit = self.b.node(Op.NEIGHBOR, current, arg=(self.axis, self.offset))
            else:
                hit = current  # constant along every axis: the neighbour sees the same value
            self._nb[node.id] = hit
        return hit

    def varies(self, node: Node) -> bool:
        return bool(self.dep.axes[node.id])

    def disc(self, node: Node) -> bool:
        return self.dep.discontinuous[node.id]

    def avg(self, node: Node) -> Node:
        current, other = self.of(node), self.nb(node)
        if other is current:
            return current
        self.neighbour_rule_used = True
        return self.mul(self.const(0.5), self.add(current, other))

    def xor(self, p: Node, q: Node) -> Node:
        return self.b.node(Op.SELECT, p, self.b.node(Op.NOT, q), q)

    def absdiff(self, x: Node, y: Node) -> Node:
        return self.b.node(Op.ABS, self.sub(x, y))

    def guarded_div(self, num: Node, den: Node, ok: Node) -> Node:
        """num / den where `ok`, else 0, without ever dividing by a tiny number."""
        safe = self.where(ok, den, self.const(1.0))
        return self.where(ok, self.div(num, safe), self.const(0.0))

    def summary(self) -> tuple[Node, Node]:
        """(number of visible flips, smallest |Δg| among them or NOTHING_SAMPLED)."""
        count, smallest = self.const(0.0), self.const(NOTHING_SAMPLED)
        b = self.b
        for flip in self.flips.values():
            visible = flip.visible[0]
            for v in flip.visible[1:]:
                visible = b.node(Op.OR, visible, v)
            seen = b.node(Op.AND, flip.flipped, visible)
            count = self.add(count, self.where(seen, self.const(1.0), self.const(0.0)))
            smallest = b.node(Op.MIN, smallest, self.where(seen, flip.size, smallest))
        return count, smallest


def comparison_g(ctx: AdeltaContext, cmp: Node) -> tuple[Node, Node]:
    """(a, b) such that the ordering comparison holds iff a - b >= 0 (or > 0). Only <, <=, >,
    >= have such a g (`nnf_clauses` yields no other): == and != have no side to move to."""
    a, b = cmp.src
    if cmp.op in (Op.GE, Op.GT):
        return a, b
    if cmp.op in (Op.LE, Op.LT):
        return b, a
    raise ValueError(f"{cmp.op.name} is not an ordering comparison")


def nnf_clauses(cond: Node) -> list[tuple[Node, float]]:
    """The comparisons under a Boolean condition with their polarity (negations pushed down).

    Source order, each clause once; a negated clause (c >= 0 under an odd number of NOTs)
    has polarity -1, so the true side of the condition is the true side of the literal.
    """
    out: list[tuple[Node, float]] = []
    seen: set[int] = set()
    stack: list[tuple[Node, float]] = [(cond, 1.0)]
    while stack:
        node, polarity = stack.pop()
        if node.op in (Op.AND, Op.OR):
            stack.extend((s, polarity) for s in reversed(node.src))
        elif node.op is Op.NOT:
            stack.append((node.src[0], -polarity))
        elif node.op in (Op.LT, Op.LE, Op.GT, Op.GE) and node.id not in seen:
            seen.add(node.id)
            out.append((node, polarity))
    return out


# select(c, l, r) = r + (l - r) H(g):
#   l̄ += f̄ [c_c],  r̄ += f̄ [not c_c],  and where c flips between the kernel ends,
#   ḡ_k += f̄ (l_n - r_n) / |g_k,n - g_k,c| for the first clause k that flipped (Eq. 2.11, §2.5.2.2)
# The jumps f̄ (l_n - r_n) of every select sharing a condition (the channels of a colour, a
# depth buffer) are summed first and divided once, when the sweep reaches the condition.
def _select(ctx: AdeltaContext, node: Node, adj: Node):
    cond, left, right = node.src
    c_now = ctx.of(cond)
    zero = ctx.const(0.0)
    grads = (None, ctx.where(c_now, adj, zero), ctx.where(c_now, zero, adj))
    if node.dtype is not DType.FLOAT or not (ctx.varies(cond) and ctx.dep.params[cond.id]):
        return grads  # no jump can be sampled along the grid
    jump = ctx.mul(adj, ctx.sub(ctx.nb(left), ctx.nb(right)))
    gate = ctx.loop_gates.get(cond.id)
    if gate is not None:  # a geometry discontinuity: the loop rule counts this jump
        jump = ctx.where(gate, zero, jump)
    ctx.jumps[cond.id] = ctx.add(ctx.jumps[cond.id], jump) if cond.id in ctx.jumps else jump
    return grads


def route_jump(ctx: AdeltaContext, cond: Node, jump: Node) -> None:
    """Send the summed jump of a condition to the first of its clauses that flipped."""
    c_now = ctx.of(cond)
    remaining = ctx.xor(c_now, ctx.nb(cond))  # only when the whole condition flips
    ctx.routed_conditions.append(c_now)
    # a flip counts (nullification, axis choice) only where the condition flips and the jump
    # reaches the output: edges hidden behind other objects have a zero jump
    visible = ctx.b.node(Op.AND, remaining, ctx.b.node(Op.NE, jump, ctx.const(0.0)))
    for clause, polarity in nnf_clauses(cond):
        a, b = comparison_g(ctx, clause)
        g_now, g_nb = ctx.sub(ctx.of(a), ctx.of(b)), ctx.sub(ctx.nb(a), ctx.nb(b))
        size = ctx.absdiff(g_nb, g_now)
        flipped = ctx.xor(ctx.of(clause), ctx.nb(clause))
        first = ctx.b.node(Op.AND, remaining, flipped)
        ok = ctx.b.node(Op.AND, first, ctx.b.node(Op.GT, size, ctx.const(TINY)))
        weight = ctx.guarded_div(jump, size, ok)
        if ctx.assignment == "root":  # the share of the edge inside this sample's box
            varies_across = bool((ctx.dep.axes[a.id] | ctx.dep.axes[b.id]) - {ctx.axis})
            weight = ctx.mul(weight, comparison_share(ctx, g_now, g_nb, size, varies_across))
        signed = weight if polarity > 0 else ctx.neg(weight)
        ctx.contribute(clause, signed)
        remaining = ctx.b.node(Op.AND, remaining, ctx.b.node(Op.NOT, flipped))
        if not (ctx.disc(a) or ctx.disc(b)):  # only H of continuous g count (§2.5)
            record = ctx.flips.setdefault(clause.id, Flip(flipped, size))
            record.visible.append(visible)
            if ctx.assignment == "root":
                ctx.injected.append((clause, signed))


# H(g) with g = a - b: the adjoint of g flows on as ā += ḡ, b̄ -= ḡ
def _greater(ctx, node, adj):
    return (adj, ctx.neg(adj))


def _less(ctx, node, adj):
    return (ctx.neg(adj), adj)


def _no_jump(ctx, node, adj):
    # == and != hold on sets of measure zero (or their complement): no Dirac term
    return (None, None)


def _routed_past(ctx, node, adj):
    # AND/OR/NOT: the select rule already sent the jump to the clause that flipped
    return (None,) * len(node.src)


# d(g h) = ½(h_c + h_n) dg + ½(g_c + g_n) dh when a factor is discontinuous (Table 2.2);
# the "biased" variant uses h_c dg + g_n dh (Eq. 2.12); both are exact discrete product rules.
def _mul(ctx: AdeltaContext, node: Node, adj: Node):
    g, h = node.src
    if not (ctx.disc(g) or ctx.disc(h)):
        return VJP_RULES[Op.MUL](ctx, node, adj)
    # a factor that no parameter reaches needs no adjoint (nor its co-factor's neighbour)
    need_g, need_h = ctx.dep.params[g.id], ctx.dep.params[h.id]
    if ctx.product_rule == "biased":
        ctx.neighbour_rule_used |= bool(need_h) and ctx.varies(g)
        return (
            ctx.mul(adj, ctx.of(h)) if need_g else None,
            ctx.mul(adj, ctx.nb(g)) if need_h else None,
        )
    return (
        ctx.mul(adj, ctx.avg(h)) if need_g else None,
        ctx.mul(adj, ctx.avg(g)) if need_h else None,
    )


# Ops that jump themselves: they take the secant whenever their argument varies along the grid.
SELF_JUMPING = frozenset({Op.FLOOR, Op.SIGN, Op.FRACT, Op.MOD})


def _secant_slope(ctx: AdeltaContext, g_now, g_nb, h_now, h_nb, fallback) -> Node:
    """(h_n - h_c) / (g_n - g_c), or `fallback` where |g_n - g_c| <= 1e-4."""
    ctx.neighbour_rule_used = True
    dg = ctx.sub(g_nb, g_now)
    ok = ctx.b.node(Op.GT, ctx.b.node(Op.ABS, dg), ctx.const(SECANT_EPS))
    secant = ctx.div(ctx.sub(h_nb, h_now), ctx.where(ok, dg, ctx.const(1.0)))
    return ctx.where(ok, secant, fallback)


def _needs_secant(ctx: AdeltaContext, op: Op, g: Node) -> bool:
    """h(g) is statically differentiable iff g is continuous or does not vary on the grid."""
    if not ctx.varies(g):
        return False
    return op in SELF_JUMPING or ctx.disc(g)


# d h(g) = h'(g) dg if h(g) is statically differentiable, else
#        = (h(g_n) - h(g_c)) / (g_n - g_c) dg (the secant; h'(g_c) when |Δg| <= 1e-4)
def _composition(ctx: AdeltaContext, node: Node, adj: Node):
    g = node.src[0]
    # h'(g_c): used when the secant is not needed or not defined (|Δg| <= 1e-4)
    (derivative,) = derivatives(ctx.b, node.op, (ctx.of(g),), ctx.of(node))
    if not _needs_secant(ctx, node.op, g):
        return (_times(ctx, adj, derivative),)
    slope = _secant_slope(ctx, ctx.of(g), ctx.nb(g), ctx.of(node), ctx.nb(node), derivative)
    return (_times(ctx, adj, slope),)


def _times(ctx: AdeltaContext, adj: Node, factor: Node) -> Node:
    """adj * factor, and exactly 0 where adj is 0. Away from its edge a jump weight is an exact
    0 that still reaches the condition's cone; 0 * an infinite derivative (sqrt at 0, a
    distance at a disk's centre) must stay 0 there, as in AD, which never reaches that cone."""
    zero = ctx.const(0.0)
    return ctx.where(ctx.b.node(Op.EQ, adj, zero), zero, ctx.mul(adj, factor))


# Binary f(a, b) with a discontinuous argument: the exact discrete chain rule
#   f(a_n, b_n) - f(a_c, b_c) = [f(a_n, b_c) - f(a_c, b_c)] + [f(a_n, b_n) - f(a_n, b_c)],
# i.e. a secant in a at b_c and a secant in b at a_n, each with the derivative as fallback.
def _binary(ctx: AdeltaContext, node: Node, adj: Node):
    a, b = node.src
    op = node.op
    a_now, b_now, out = ctx.of(a), ctx.of(b), ctx.of(node)
    da, db = derivatives(ctx.b, op, (a_now, b_now), out)
    secant_a, secant_b = _needs_secant(ctx, op, a), _needs_secant(ctx, op, b)
    if not (secant_a or secant_b):
        return (_times(ctx, adj, da), _times(ctx, adj, db))
    a_nb, b_nb = ctx.nb(a), ctx.nb(b)
    mixed = ctx.b.node(op, a_nb, b_now)  # f(a_n, b_c)
    slope_a = _secant_slope(ctx, a_now, a_nb, out, mixed, da) if secant_a else da
    if secant_b:
        db_at_a_nb = derivatives(ctx.b, op, (a_nb, b_now), mixed)[1]
        slope_b = _secant_slope(ctx, b_now, b_nb, mixed, ctx.nb(node), db_at_a_nb)
    else:
        slope_b = db
    return (_times(ctx, adj, slope_a), _times(ctx, adj, slope_b))


# Ops whose Aδ rule is AD's, and why no neighbour value changes it.
AS_IN_AD: dict[Op, str] = {
    Op.NEG: "linear: Table 2.2's sum rule is AD's",
    Op.ADD: "linear: Table 2.2's sum rule is AD's",
    Op.SUB: "linear: Table 2.2's sum rule is AD's",
    Op.MIN: "C0 kink: AD always, the text's default (spec §14 D9)",
    Op.MAX: "C0 kink: AD always, the text's default (spec §14 D9)",
    Op.ABS: "C0 kink: AD always, like min/max (spec §14 D8)",
    Op.NEIGHBOR: "a read of another sample: its adjoint shifts back, as in AD",
}

ADELTA_RULES: dict[Op, Rule[AdeltaContext]] = {
    **{op: VJP_RULES[op] for op in AS_IN_AD},
    # products: the averaged co-factor (Table 2.2)
    Op.MUL: _mul,
    # h(g): h'(g) from the partials table, or the secant
    Op.SQRT: _composition,
    Op.EXP: _composition,
    Op.LOG: _composition,
    Op.SIN: _composition,
    Op.COS: _composition,
    Op.TAN: _composition,
    Op.ERF: _composition,
    Op.FLOOR: _composition,
    Op.SIGN: _composition,
    Op.FRACT: _composition,
    # f(a, b): the partials, or a secant in each discontinuous argument
    Op.DIV: _binary,
    Op.POW: _binary,
    Op.ATAN2: _binary,
    Op.MOD: _binary,
    # the jumps: select, H(a - b) and the Boolean conditions between them
    Op.SELECT: _select,
    Op.GE: _greater,
    Op.GT: _greater,
    Op.LE: _less,
    Op.LT: _less,
    Op.EQ: _no_jump,
    Op.NE: _no_jump,
    Op.AND: _routed_past,
    Op.OR: _routed_past,
    Op.NOT: _routed_past,
}
# Leaves have no sources, so no rule: the sweep stops there.
assert set(ADELTA_RULES) | LEAF == set(Op), "every op needs an Aδ rule"
