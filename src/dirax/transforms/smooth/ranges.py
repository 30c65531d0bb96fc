"""Value ranges of a program's nodes by interval arithmetic, for the smoothing transform.

Part of `transforms.smooth`. `value_ranges(graph)` gives every float node an interval
[lo, hi] (possibly infinite) that contains its value at every sample, from one forward pass
with the usual interval rules (axes, parameters and inputs are unbounded; RANDOM is [0, 1);
sin, cos, fract, clamps and selects bound what they produce). The adaptive Gaussian rule uses
it where a Gaussian's tails would be badly wrong: a high power of a value known to lie in a
bounded interval, such as the clamped cosine of a Phong highlight (see `rules.smooth_power`).
"""

from __future__ import annotations

import math

from dirax.ir.graph import Graph
from dirax.ir.ops import DType, Op

INF = math.inf
EVERYTHING = (-INF, INF)
Interval = tuple[float, float]


def _hull(*values: float) -> Interval:
    if any(math.isnan(v) for v in values):  # e.g. inf - inf: nothing is known
        return EVERYTHING
    return (min(values), max(values))


def _mul(a: Interval, b: Interval) -> Interval:
    products = []
    for x in a:
        for y in b:
            products.append(0.0 if x == 0.0 or y == 0.0 else x * y)  # 0 * inf bounds nothing new
    return _hull(*products)


def _div(a: Interval, b: Interval) -> Interval:
    if b[0] <= 0.0 <= b[1]:
        return EVERYTHING
    return _mul(a, (1.0 / b[1], 1.0 / b[0]))


def _power(v: float, p: float) -> float:
    try:
        return v**p
    except OverflowError:
        return INF


def _pow(a: Interval, p: float) -> Interval:
    lo, hi = a
    if lo >= 0.0 and p > 0:  # x^p is increasing on x >= 0
        return (_power(lo, p), _power(hi, p) if math.isfinite(hi) else INF)
    if float(p).is_integer() and p >= 0 and int(p) % 2 == 0:  # even: |x|^p
        m = max(abs(lo), abs(hi))
        return (0.0 if lo <= 0.0 <= hi else _power(min(abs(lo), abs(hi)), p), _power(m, p))
    if float(p).is_integer() and p > 0 and math.isfinite(lo) and math.isfinite(hi):  # odd
        return (_power(lo, p), _power(hi, p))
    return EVERYTHING


def _node_range(op: Op, arg, s: list[Interval], consts: list) -> Interval:
    if op is Op.NEG:
        return (-s[0][1], -s[0][0])
    if op is Op.ADD:
        return _hull(s[0][0] + s[1][0], s[0][1] + s[1][1])
    if op is Op.SUB:
        return _hull(s[0][0] - s[1][1], s[0][1] - s[1][0])
    if op is Op.MUL:
        return _mul(s[0], s[1])
    if op is Op.DIV:
        return _div(s[0], s[1])
    if op is Op.POW:
        return _pow(s[0], consts[1]) if consts[1] is not None else EVERYTHING
    if op is Op.MIN:
        return (min(s[0][0], s[1][0]), min(s[0][1], s[1][1]))
    if op is Op.MAX:
        return (max(s[0][0], s[1][0]), max(s[0][1], s[1][1]))
    if op is Op.ABS:
        lo, hi = s[0]
        return (0.0 if lo <= 0.0 <= hi else min(abs(lo), abs(hi)), max(abs(lo), abs(hi)))
    if op is Op.SQRT:
        return (math.sqrt(max(s[0][0], 0.0)), math.sqrt(s[0][1]) if s[0][1] >= 0 else 0.0)
    if op is Op.EXP:
        return (math.exp(min(s[0][0], 700.0)), math.exp(min(s[0][1], 700.0)))
    if op in (Op.SIN, Op.COS, Op.SIGN, Op.ERF):
        return (-1.0, 1.0)
    if op is Op.ATAN2:
        return (-math.pi, math.pi)
    if op is Op.FRACT:
        return (0.0, 1.0)
    if op is Op.FLOOR:
        lo, hi = s[0]
        return (
            math.floor(lo) if math.isfinite(lo) else lo,
            math.floor(hi) if math.isfinite(hi) else hi,
        )
    if op is Op.MOD and consts[1] is not None and consts[1] > 0:
        return (0.0, consts[1])
    if op is Op.SELECT:
        return _hull(s[1][0], s[1][1], s[2][0], s[2][1])
    if op is Op.NEIGHBOR:
        return s[0]
    return EVERYTHING  # log, tan, mod by a variable, ...


def value_ranges(graph: Graph) -> dict[int, Interval]:
    """node id -> an interval holding the node's value everywhere (bools: [0, 1])."""
    out: dict[int, Interval] = {}
    for n in graph.nodes:
        if n.dtype is DType.BOOL:
            out[n.id] = (0.0, 1.0)
        elif n.op is Op.CONST:
            out[n.id] = (float(n.arg), float(n.arg))
        elif n.op is Op.RANDOM:
            out[n.id] = (0.0, 1.0)
        elif not n.src:
            out[n.id] = EVERYTHING
        else:
            consts = [float(s.arg) if s.op is Op.CONST else None for s in n.src]
            out[n.id] = _node_range(n.op, n.arg, [out[s.id] for s in n.src], consts)
    return out
