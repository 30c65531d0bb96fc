"""The local partial derivatives of every op: the one derivative table of AD and Aδ.

Sits under both gradient transforms. For an op f(x_1, ..., x_n), `PARTIALS[op](b, args, out)`
gives ∂f/∂x_i at the argument nodes `args` (with `out` = f(args)), one entry per source, built
with the graph builder `b`; None where the partial is zero almost everywhere (the steps).
Classic AD (`transforms.ad`) turns each entry into adjoint·∂ (`Partial.times`). Aδ
(`transforms.adelta.rules`) uses the same ∂ wherever no jump is involved and as the fallback of
its secant rule (`Partial.value`); only its rules for jumps are its own.

A partial is kept as a product ±factor·inner/divisor, gated by a condition, rather than as
one node, so that each reader builds its best form from the same entry: AD applies it to the
adjoint, dividing that first (adj / y: one operation, where adj·(1/y) would be two and round
twice); Aδ needs ∂ on its own (1 / y). `inner` lets one partial reuse another:
∂(x/y)/∂y = -(x/y)·∂(x/y)/∂x shares the reciprocal 1/y. Gates are selects, not products
with 0 or 1, so an infinite adjoint of the branch not taken gives 0, not NaN. With these
forms both transforms build the graphs their own copies of the rules built before.

Ops without a local partial say why in `WITHOUT_PARTIALS`; a test checks that every op is in
exactly one of the two tables.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from dirax.ir.node import GraphBuilder, Node
from dirax.ir.ops import COMPARISON, LEAF, LOGIC, Op

TWO_OVER_SQRT_PI = 1.1283791670955126  # erf'(0)


@dataclass(frozen=True)
class Partial:
    """∂ = ±factor·inner / divisor, and 0 where `only_where` is false or `except_where` is
    true (a missing factor, inner partial or divisor is 1)."""

    factor: Node | None = None
    inner: Partial | None = None
    divisor: Node | None = None
    negated: bool = False
    only_where: Node | None = None
    except_where: Node | None = None

    def times(self, b: GraphBuilder, adj: Node) -> Node:
        """adj·∂, in this order: ±((adj·inner) / divisor)·factor."""
        scaled = adj if self.inner is None else self.inner.times(b, adj)
        if self.divisor is not None:
            scaled = b.node(Op.DIV, scaled, self.divisor)
        if self.factor is not None:
            scaled = b.node(Op.MUL, scaled, self.factor)
        return self._signed_and_gated(b, scaled)

    def value(self, b: GraphBuilder) -> Node:
        """∂ as one node: ±(factor·inner) / divisor."""
        top = self.factor
        if self.inner is not None:
            inner = self.inner.value(b)
            top = inner if top is None else b.node(Op.MUL, top, inner)
        if top is None:
            top = b.const(1.0)
        ratio = top if self.divisor is None else b.node(Op.DIV, top, self.divisor)
        return self._signed_and_gated(b, ratio)

    def _signed_and_gated(self, b: GraphBuilder, x: Node) -> Node:
        if self.negated:
            x = b.node(Op.NEG, x)
        if self.only_where is not None:
            x = b.node(Op.SELECT, self.only_where, x, b.const(0.0))
        if self.except_where is not None:
            x = b.node(Op.SELECT, self.except_where, b.const(0.0), x)
        return x


# (builder, argument nodes, output node) -> one partial (or None: zero) per source
PartialsOf = Callable[[GraphBuilder, tuple[Node, ...], Node], tuple[Partial | None, ...]]

ONE = Partial()
MINUS_ONE = Partial(negated=True)


# d(-x) = -dx
def _neg(b, args, out):
    return (MINUS_ONE,)


# d(x + y) = dx + dy
def _add(b, args, out):
    return (ONE, ONE)


# d(x - y) = dx - dy
def _sub(b, args, out):
    return (ONE, MINUS_ONE)


# d(x y) = y dx + x dy
def _mul(b, args, out):
    x, y = args
    return (Partial(factor=y), Partial(factor=x))


# d(x / y) = dx / y - (x / y) dy / y:  ∂/∂x = 1 / y,  ∂/∂y = -(x / y) ∂/∂x
def _div(b, args, out):
    by_x = Partial(divisor=args[1])
    return (by_x, Partial(factor=out, inner=by_x, negated=True))


# d(x^y) = y x^(y-1) dx + log(x) x^y dy
def _pow(b, args, out):
    x, y = args
    power_below = b.node(Op.POW, x, b.node(Op.SUB, y, b.const(1.0)))
    return (
        Partial(factor=b.node(Op.MUL, y, power_below)),
        Partial(factor=b.node(Op.MUL, b.node(Op.LOG, x), out)),
    )


# d sqrt(x) = 0.5 dx / sqrt(x)   (halved first, then divided)
def _sqrt(b, args, out):
    return (Partial(inner=Partial(factor=b.const(0.5)), divisor=out),)


# d exp(x) = exp(x) dx
def _exp(b, args, out):
    return (Partial(factor=out),)


# d log(x) = dx / x
def _log(b, args, out):
    return (Partial(divisor=args[0]),)


# d sin(x) = cos(x) dx
def _sin(b, args, out):
    return (Partial(factor=b.node(Op.COS, args[0])),)


# d cos(x) = -sin(x) dx
def _cos(b, args, out):
    return (Partial(factor=b.node(Op.SIN, args[0]), negated=True),)


# d tan(x) = (1 + tan(x)^2) dx
def _tan(b, args, out):
    return (Partial(factor=b.node(Op.ADD, b.const(1.0), b.node(Op.MUL, out, out))),)


# d erf(x) = (2 / sqrt(pi)) exp(-x^2) dx
def _erf(b, args, out):
    x = args[0]
    bell = b.node(Op.EXP, b.node(Op.NEG, b.node(Op.MUL, x, x)))
    return (Partial(factor=b.node(Op.MUL, b.const(TWO_OVER_SQRT_PI), bell)),)


# d atan2(y, x) = (x dy - y dx) / (x^2 + y^2)
def _atan2(b, args, out):
    y, x = args
    r2 = b.node(Op.ADD, b.node(Op.MUL, x, x), b.node(Op.MUL, y, y))
    return (Partial(factor=x, divisor=r2), Partial(factor=y, divisor=r2, negated=True))


# d min(x, y) = dx where x <= y else dy   (ties go to the first operand)
def _min(b, args, out):
    take_x = b.node(Op.LE, *args)
    return (Partial(only_where=take_x), Partial(except_where=take_x))


# d max(x, y) = dx where x >= y else dy
def _max(b, args, out):
    take_x = b.node(Op.GE, *args)
    return (Partial(only_where=take_x), Partial(except_where=take_x))


# d |x| = sign(x) dx
def _abs(b, args, out):
    return (Partial(factor=b.node(Op.SIGN, args[0])),)


# d floor(x) = 0 and d sign(x) = 0 almost everywhere (the steps themselves are Aδ's business)
def _step(b, args, out):
    return (None,)


# d fract(x) = dx almost everywhere (the jumps at integers get nothing)
def _fract(b, args, out):
    return (ONE,)


# d mod(a, b) = da - floor(a / b) db almost everywhere
def _mod(b, args, out):
    quotient = b.node(Op.FLOOR, b.node(Op.DIV, *args))
    return (ONE, Partial(factor=quotient, negated=True))


# d select(c, x, y) = select(c, dx, dy); the condition gets nothing
def _select(b, args, out):
    c = args[0]
    return (None, Partial(only_where=c), Partial(except_where=c))


PARTIALS: dict[Op, PartialsOf] = {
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
    Op.ERF: _erf,
    Op.ATAN2: _atan2,
    Op.MIN: _min,
    Op.MAX: _max,
    Op.ABS: _abs,
    Op.FLOOR: _step,
    Op.SIGN: _step,
    Op.FRACT: _fract,
    Op.MOD: _mod,
    Op.SELECT: _select,
}

# Ops with no local partial, on purpose, and why.
WITHOUT_PARTIALS: dict[Op, str] = {
    **{op: "a leaf: no sources" for op in LEAF},
    **{op: "bool-valued: a step in its float inputs, no derivative" for op in COMPARISON},
    **{op: "bool -> bool: nothing to differentiate" for op in LOGIC},
    Op.NEIGHBOR: "not pointwise: its adjoint is the opposite shift, a rule of its own",
}
assert not set(PARTIALS) & set(WITHOUT_PARTIALS), "an op is either differentiable or not"
assert set(PARTIALS) | set(WITHOUT_PARTIALS) == set(Op), "every op needs a partials entry"


def derivatives(b: GraphBuilder, op: Op, args: tuple[Node, ...], out: Node) -> tuple[Node, ...]:
    """∂op/∂arg_i at `args` as nodes (a constant 0 where the partial is zero)."""
    return tuple(b.const(0.0) if p is None else p.value(b) for p in PARTIALS[op](b, args, out))
