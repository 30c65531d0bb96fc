"""Forward-mode derivatives along the sampling axes, for the affine ρ of §2.1.4 (Eq. 5.14).

Part of `transforms.smooth`: `Tangents.of(node, axis)` is the node of the output graph that
computes ∂node/∂x_axis of the *original* program at the sample (classic AD: jumps have
derivative 0, select differentiates the taken branch). One rule per op in `TANGENT_RULES`, each
with its identity; bool-valued ops have no tangent. Exact for affine nodes, so the affine ρ is
exact there, and robust in float32 (no finite differences).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from dirax.ir.node import Node
from dirax.ir.ops import COMPARISON, LEAF, LOGIC, DType, Op

if TYPE_CHECKING:  # context.py imports this module
    from dirax.transforms.smooth.context import SmoothContext


# d(-x) = -dx
def _neg(c, n, v, d):
    return c.neg(d[0])


# d(x ± y) = dx ± dy
def _add(c, n, v, d):
    return c.add(d[0], d[1])


def _sub(c, n, v, d):
    return c.sub(d[0], d[1])


# d(x y) = y dx + x dy
def _mul(c, n, v, d):
    return c.add(c.mul(d[0], v[1]), c.mul(v[0], d[1]))


# d(x / y) = (dx - (x / y) dy) / y
def _div(c, n, v, d):
    return c.div(c.sub(d[0], c.mul(c.div(v[0], v[1]), d[1])), v[1])


# d(x^y) = y x^(y-1) dx + log(x) x^y dy
def _pow(c, n, v, d):
    dx = c.mul(d[0], c.mul(v[1], c.f(Op.POW, v[0], c.sub(v[1], c.const(1.0)))))
    if c.is_zero(d[1]):
        return dx
    return c.add(dx, c.mul(d[1], c.mul(c.f(Op.LOG, v[0]), c.f(Op.POW, v[0], v[1]))))


# d sqrt(x) = dx / (2 sqrt(x))
def _sqrt(c, n, v, d):
    return c.div(d[0], c.mul(c.const(2.0), c.f(Op.SQRT, v[0])))


# d exp(x) = exp(x) dx;  d log(x) = dx / x
def _exp(c, n, v, d):
    return c.mul(d[0], c.f(Op.EXP, v[0]))


def _log(c, n, v, d):
    return c.div(d[0], v[0])


# d sin = cos dx;  d cos = -sin dx;  d tan = (1 + tan²) dx
def _sin(c, n, v, d):
    return c.mul(d[0], c.f(Op.COS, v[0]))


def _cos(c, n, v, d):
    return c.neg(c.mul(d[0], c.f(Op.SIN, v[0])))


def _tan(c, n, v, d):
    return c.mul(d[0], c.add(c.const(1.0), c.sq(c.f(Op.TAN, v[0]))))


# d erf(x) = (2 / √π) exp(-x²) dx
def _erf(c, n, v, d):
    return c.mul(d[0], c.mul(c.const(2 / math.sqrt(math.pi)), c.f(Op.EXP, c.neg(c.sq(v[0])))))


# d atan2(y, x) = (x dy - y dx) / (x² + y²)
def _atan2(c, n, v, d):
    num = c.sub(c.mul(v[1], d[0]), c.mul(v[0], d[1]))
    return c.div(num, c.add(c.sq(v[0]), c.sq(v[1])))


# d min(x, y) = dx where x <= y else dy;  d max likewise with >=;  d|x| = sign(x) dx
def _min(c, n, v, d):
    return c.where(c.f(Op.LE, v[0], v[1]), d[0], d[1])


def _max(c, n, v, d):
    return c.where(c.f(Op.GE, v[0], v[1]), d[0], d[1])


def _abs(c, n, v, d):
    return c.mul(d[0], c.f(Op.SIGN, v[0]))


# floor, sign: 0 almost everywhere;  d fract(x) = dx;  d mod(a, b) = da - floor(a / b) db
def _zero(c, n, v, d):
    return c.const(0.0)


def _fract(c, n, v, d):
    return d[0]


def _mod(c, n, v, d):
    return c.sub(d[0], c.mul(c.f(Op.FLOOR, c.div(v[0], v[1])), d[1]))


# d select(k, a, b) = select(k, da, db)
def _select(c, n, v, d):
    return c.where(v[0], d[1], d[2])


TANGENT_RULES = {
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
    Op.FLOOR: _zero,
    Op.SIGN: _zero,
    Op.FRACT: _fract,
    Op.MOD: _mod,
    Op.SELECT: _select,
}
# bool-valued ops have no tangent; leaves and NEIGHBOR are handled by `Tangents.of`
NO_TANGENT = COMPARISON | LOGIC | LEAF | frozenset({Op.NEIGHBOR})
assert set(TANGENT_RULES) | NO_TANGENT == set(Op), "every op needs a tangent rule or a reason"


@dataclass
class Tangents:
    """Memoised ∂node/∂x_axis (nodes of the output graph) for nodes of the input graph."""

    ctx: SmoothContext
    _memo: dict[tuple[int, int], Node] = field(default_factory=dict)
    _values: dict[int, Node] = field(default_factory=dict)

    def value(self, node: Node) -> Node:
        """The plain value of an input-graph node, rebuilt in the output graph."""
        hit = self._values.get(node.id)
        if hit is None:
            b = self.ctx.b
            if node.op is Op.CONST:
                hit = b.const(node.arg)
            elif not node.src:
                hit = b.leaf(node.op, node.arg, node.loc)
            else:
                hit = b.node(node.op, *[self.value(s) for s in node.src], arg=node.arg)
            self._values[node.id] = hit
        return hit

    def of(self, node: Node, axis: int) -> Node:
        c = self.ctx
        stack: list[tuple[Node, bool]] = [(node, False)]
        while stack:  # iterative post-order that stops at nodes already differentiated
            n, expanded = stack.pop()
            key = (n.id, axis)
            if key in self._memo:
                continue
            if not expanded:
                stack.append((n, True))
                stack.extend((s, False) for s in reversed(n.src) if (s.id, axis) not in self._memo)
                continue
            if axis not in c.axes_of[n.id] or n.dtype is DType.BOOL:
                out = c.const(0.0)  # (a bool's tangent is never read: select ignores it)
            elif n.op is Op.AXIS:
                out = c.const(1.0)
            elif n.op is Op.NEIGHBOR:
                out = c.b.node(Op.NEIGHBOR, self._memo[(n.src[0].id, axis)], arg=n.arg)
            else:
                values = [self.value(s) for s in n.src]
                tangents = [self._memo[(s.id, axis)] for s in n.src]
                out = TANGENT_RULES[n.op](c, n, values, tangents)
            self._memo[key] = out
        return self._memo[(node.id, axis)]
