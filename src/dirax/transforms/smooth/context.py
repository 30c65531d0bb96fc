"""The state of one smoothing pass: (mean, variance) per node, and arithmetic that folds zeros.

Part of the smoothing transform (`transforms.smooth`). Every value of the input program is
summarised by a `Stat` of two IR nodes in the output graph: its mean and its variance (a bool
value by the probability p that it holds, with variance p (1 - p)). `SmoothContext` builds
those nodes through one `GraphBuilder` and adds the few helpers every rule needs: arithmetic
that drops terms multiplied by a constant zero (so parameter-only parts of a program stay as
small as in the original), the Gaussian CDF, and the correlation ρ between two operands
(§2.1.4: zero, constant by sampling, or affine from derivatives along the sampling axes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from dirax.ir.graph import Graph
from dirax.ir.node import GraphBuilder, Node
from dirax.ir.ops import DType, Op
from dirax.transforms.smooth.tangents import Tangents

SQRT2 = math.sqrt(2.0)
TINY = 1e-12  # a standard deviation below this is treated as zero (guards divisions)


@dataclass(frozen=True)
class Stat:
    """Mean and variance of one value, as nodes of the output graph (bools: p, p (1 - p))."""

    mean: Node
    var: Node
    is_bool: bool = False
    value: Node | None = None  # the exact value (a bool node for bools) when var is exactly 0


@dataclass
class SmoothContext:
    """One pass over `graph`: the builder, the per-node stats and the ρ machinery."""

    b: GraphBuilder
    graph: Graph
    sigmas: tuple[float, ...]  # input σ per sampling axis
    axes_of: dict[int, frozenset]  # node id -> sampling axes it depends on
    rho_table: dict[int, float] = field(default_factory=dict)  # constant-ρ mode, per node id
    ranges: dict[int, tuple[float, float]] = field(default_factory=dict)  # `ranges.value_ranges`
    stats: dict[int, Stat] = field(default_factory=dict)
    _tangents: Tangents | None = None  # made on first use

    # --- arithmetic on output nodes, dropping exact zeros -----------------------------------
    def const(self, v: float) -> Node:
        return self.b.const(float(v))

    def is_zero(self, n: Node) -> bool:
        return n.op is Op.CONST and n.arg == 0.0

    def add(self, x: Node, y: Node) -> Node:
        return self.b.node(Op.ADD, x, y)

    def sub(self, x: Node, y: Node) -> Node:
        if self.is_zero(x):
            return self.neg(y)
        return self.b.node(Op.SUB, x, y)

    def neg(self, x: Node) -> Node:
        return self.b.node(Op.NEG, x)

    def mul(self, x: Node, y: Node) -> Node:
        if self.is_zero(x) or self.is_zero(y):
            return self.const(0.0)
        return self.b.node(Op.MUL, x, y)

    def div(self, x: Node, y: Node) -> Node:
        if self.is_zero(x):
            return self.const(0.0)
        return self.b.node(Op.DIV, x, y)

    def sq(self, x: Node) -> Node:
        return self.mul(x, x)

    def f(self, op: Op, *src: Node) -> Node:
        return self.b.node(op, *src)

    def where(self, cond: Node, x: Node, y: Node) -> Node:
        return self.b.node(Op.SELECT, cond, x, y)

    def lt(self, x: Node, y: Node) -> Node:
        return self.b.node(Op.LT, x, y)

    def maximum(self, x: Node, y: Node) -> Node:
        return self.b.node(Op.MAX, x, y)

    def minimum(self, x: Node, y: Node) -> Node:
        return self.b.node(Op.MIN, x, y)

    def sqrt(self, v: Node) -> Node:
        if self.is_zero(v):
            return v
        return self.f(Op.SQRT, self.maximum(v, self.const(0.0)))

    def nonneg(self, v: Node) -> Node:
        """max(v, 0): a variance computed as E[Y^2] - E[Y]^2 can round below zero."""
        if self.is_zero(v) or v.op is Op.CONST:
            return self.const(max(float(v.arg), 0.0))
        return self.maximum(v, self.const(0.0))

    def safe_sigma(self, sd: Node) -> Node:
        return self.maximum(sd, self.const(TINY))

    def phi(self, z: Node) -> Node:
        """The standard normal CDF Φ(z) = (1 + erf(z / √2)) / 2."""
        e = self.f(Op.ERF, self.mul(z, self.const(1.0 / SQRT2)))
        return self.mul(self.const(0.5), self.add(self.const(1.0), e))

    def pdf(self, z: Node) -> Node:
        """The standard normal density φ(z) = exp(-z^2 / 2) / √(2π)."""
        e = self.f(Op.EXP, self.mul(self.const(-0.5), self.sq(z)))
        return self.mul(self.const(1.0 / math.sqrt(2.0 * math.pi)), e)

    def as_float(self, cond: Node) -> Node:
        return self.where(cond, self.const(1.0), self.const(0.0))

    def exact(self, mean: Node) -> Stat:
        """A value known without uncertainty."""
        if mean.dtype is DType.BOOL:
            return Stat(self.as_float(mean), self.const(0.0), True, mean)
        return Stat(mean, self.const(0.0), False, mean)

    def crisp(self, s: Stat) -> Node:
        """A stat as a plain value: the exact value if known, else the mean (bools: p > 1/2)."""
        if s.value is not None:
            return s.value
        return self.lt(self.const(0.5), s.mean) if s.is_bool else s.mean

    def bernoulli(self, p: Node) -> Stat:
        return Stat(p, self.nonneg(self.mul(p, self.sub(self.const(1.0), p))), True)

    def tangents(self) -> Tangents:
        """The forward-mode derivatives (and plain values) of input-graph nodes, made once."""
        if self._tangents is None:
            self._tangents = Tangents(self)
        return self._tangents

    # --- ρ (§2.1.4) --------------------------------------------------------------------------
    def rho(self, node: Node, a: Node, b: Node, mode: str) -> Node:
        """The correlation of the operands a, b (nodes of the input graph) of `node`."""
        if a is b:
            return self.const(1.0)  # identical operands: exactly correlated (symbolic step)
        if not (self.axes_of[a.id] & self.axes_of[b.id]):
            return self.const(0.0)  # no shared random input
        if mode == "zero":
            return self.const(0.0)
        if mode == "constant":
            return self.const(self.rho_table.get(node.id, 0.0))
        return self._affine_rho(a, b)

    # ρ = Σ a_i b_i σ_i² / sqrt(Σ a_i² σ_i² Σ b_i² σ_i²), a_i = ∂a/∂x_i (Eq. 5.14 with the input
    # variances as weights; Eq. 5.14 itself when all σ_i are equal), a_i by forward-mode AD
    def _affine_rho(self, a: Node, b: Node) -> Node:
        tangents = self.tangents()
        dot = aa = bb = self.const(0.0)
        for axis, sigma in enumerate(self.sigmas):
            if sigma == 0.0:
                continue
            w = self.const(sigma * sigma)
            da, db = tangents.of(a, axis), tangents.of(b, axis)
            dot = self.add(dot, self.mul(w, self.mul(da, db)))
            aa = self.add(aa, self.mul(w, self.sq(da)))
            bb = self.add(bb, self.mul(w, self.sq(db)))
        den = self.sqrt(self.mul(aa, bb))
        ok = self.lt(self.const(1e-30), den)
        r = self.div(dot, self.where(ok, den, self.const(1.0)))
        r = self.minimum(self.maximum(r, self.const(-1.0)), self.const(1.0))
        return self.where(ok, r, self.const(0.0))
