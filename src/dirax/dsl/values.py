"""Traced values: `Expr` (one scalar or bool per sample) and `Vec` (2 to 4 of them).

Operator overloading records IR nodes into the active trace. Sugar reduces to a few
primitives (`a - b` is SUB, `a > b` is LT with swapped operands, ...). Plain Python and NumPy
numbers mix freely with traced values; a Python `if` on a traced value raises an error that
names the user's line and points to `dx.select`.
"""

from __future__ import annotations

import numbers

import numpy as np

from dirax.dsl.trace import Trace, trace_error, user_location
from dirax.ir.node import Node
from dirax.ir.ops import DType, Op

Number = numbers.Real


def is_number(value) -> bool:
    return isinstance(value, Number | np.number | np.bool_) and not isinstance(value, Expr)


class Arithmetic:
    """The arithmetic operators of traced scalars and vectors, written once: each builds its
    node through `binary` / `unary` / `power`, which handle both (and broadcast scalars)."""

    __slots__ = ()

    def __add__(self, o):
        return binary(Op.ADD, self, o)

    def __radd__(self, o):
        return binary(Op.ADD, o, self)

    def __sub__(self, o):
        return binary(Op.SUB, self, o)

    def __rsub__(self, o):
        return binary(Op.SUB, o, self)

    def __mul__(self, o):
        return binary(Op.MUL, self, o)

    def __rmul__(self, o):
        return binary(Op.MUL, o, self)

    def __truediv__(self, o):
        return binary(Op.DIV, self, o)

    def __rtruediv__(self, o):
        return binary(Op.DIV, o, self)

    def __mod__(self, o):
        return binary(Op.MOD, self, o)

    def __rmod__(self, o):
        return binary(Op.MOD, o, self)

    def __neg__(self):
        return unary(Op.NEG, self)

    def __abs__(self):
        return unary(Op.ABS, self)

    def __pow__(self, exponent):
        return power(self, exponent)


class Expr(Arithmetic):
    """A traced scalar. Build them with arithmetic on axes and parameters, never directly."""

    __slots__ = ("node", "trace")
    __array_ufunc__ = None  # NumPy scalars defer to our reflected operators

    def __init__(self, node: Node, trace: Trace):
        self.node = node
        self.trace = trace

    @property
    def is_bool(self) -> bool:
        return self.node.dtype is DType.BOOL

    def __repr__(self) -> str:
        return f"Expr({self.node!r})"

    def __bool__(self):
        raise trace_error(
            "a traced value was used as a Python bool (an `if`, `while`, `and`, `or`, `not` or "
            "a chained comparison). The value differs per sample, so Python cannot branch on it: "
            "use dx.select(cond, a, b) for if/else, and &, |, ~ to combine conditions."
        )

    def __float__(self):
        raise trace_error(
            "a traced value was converted to a Python float; it has one value per sample. "
            "Keep it as a dirax value (use dx functions instead of math/numpy ones)."
        )

    __int__ = __index__ = __float__

    def __iter__(self):
        raise trace_error("a traced scalar is not iterable; use dx.vec3(...) for vectors")

    __hash__ = object.__hash__

    # arithmetic (`Arithmetic`) and:
    def __pos__(self):
        return self

    def __rpow__(self, base):
        raise trace_error("a traced exponent needs dx.pow(base, exponent), not base ** exponent")

    # comparisons ------------------------------------------------------------------------------
    def __lt__(self, o):
        return binary(Op.LT, self, o)

    def __le__(self, o):
        return binary(Op.LE, self, o)

    def __gt__(self, o):
        return binary(Op.GT, self, o)

    def __ge__(self, o):
        return binary(Op.GE, self, o)

    def __eq__(self, o):
        return binary(Op.EQ, self, o)

    def __ne__(self, o):
        return binary(Op.NE, self, o)

    # booleans ---------------------------------------------------------------------------------
    def __and__(self, o):
        return logic(Op.AND, self, o)

    __rand__ = __and__

    def __or__(self, o):
        return logic(Op.OR, self, o)

    __ror__ = __or__

    def __invert__(self):
        return logic(Op.NOT, self)


# --- recording helpers -------------------------------------------------------------------------


def trace_of(*values) -> Trace | None:
    for v in values:
        if isinstance(v, Expr):
            return v.trace
        if isinstance(v, Vec):
            t = trace_of(*v.items)
            if t is not None:
                return t
    return None


def as_node(value, trace: Trace, want: DType = DType.FLOAT) -> Node:
    """A node for `value`; bools used as numbers become select(b, 1, 0)."""
    if isinstance(value, Expr):
        node = value.node
    elif is_number(value):
        return trace.builder.const(bool(value) if want is DType.BOOL else float(value))
    elif isinstance(value, Vec):
        raise trace_error(f"expected a scalar, got a vec{len(value)}")
    else:
        raise trace_error(f"cannot use a {type(value).__name__} in a dirax program")
    if node.dtype is want:
        return node
    if want is DType.FLOAT:
        b = trace.builder
        return b.node(Op.SELECT, node, b.const(1.0), b.const(0.0), loc=user_location())
    raise trace_error("a number was used where a condition is needed; compare it, e.g. v > 0")


def record(op: Op, args, want: DType = DType.FLOAT, arg=None):
    """Record op(*args) and wrap it; plain numbers are folded by Python's own NumPy semantics."""
    trace = trace_of(*args)
    if trace is None:  # every operand is a plain number: compute it now
        from dirax.ir.semantics import SEMANTICS

        with np.errstate(all="ignore"):
            out = SEMANTICS[op](*[np.float64(a) if want is DType.FLOAT else bool(a) for a in args])
        return bool(out) if isinstance(out, np.bool_) else float(out)
    nodes = [as_node(a, trace, want) for a in args]
    return Expr(trace.builder.node(op, *nodes, arg=arg, loc=user_location()), trace)


def unary(op: Op, x):
    if isinstance(x, Vec):
        return x.map(lambda c: unary(op, c))
    return record(op, (x,))


def binary(op: Op, a, b):
    if isinstance(a, Vec) or isinstance(b, Vec):
        return zip_vec(lambda u, v: binary(op, u, v), a, b)
    if not (isinstance(a, Expr | Number | np.number) and isinstance(b, Expr | Number | np.number)):
        return NotImplemented
    return record(op, (a, b))


def logic(op: Op, *args):
    for a in args:
        if isinstance(a, Expr) and not a.is_bool:
            raise trace_error(
                "&, | and ~ combine conditions (comparisons); got a number. Compare it first."
            )
    return record(op, args, want=DType.BOOL)


def power(x, exponent):
    """x ** c for a constant c; small integer and half exponents become cheaper exact forms."""
    if not is_number(exponent):
        raise trace_error("x ** e needs a constant exponent; use dx.pow(x, e) for a traced one")
    if isinstance(x, Vec):
        return x.map(lambda c: power(c, exponent))
    c = float(exponent)
    if c == 0.0:
        return 1.0
    if c == 1.0:
        return x
    if c == 2.0:
        return binary(Op.MUL, x, x)
    if c == 0.5:
        return unary(Op.SQRT, x)
    if c == -1.0:
        return binary(Op.DIV, 1.0, x)
    return binary(Op.POW, x, c)


# --- vectors -----------------------------------------------------------------------------------

_SWIZZLE_SETS = ("xyzw", "rgba")


class Vec(Arithmetic):
    """A small vector (2 to 4 components) of traced scalars or numbers; componentwise ops."""

    __slots__ = ("items",)
    __array_ufunc__ = None

    def __init__(self, *items):
        if len(items) == 1 and isinstance(items[0], list | tuple | np.ndarray):
            items = tuple(items[0])
        flat = []
        for item in items:
            flat.extend(item.items if isinstance(item, Vec) else (item,))
        if not 1 <= len(flat) <= 4:
            raise trace_error(f"vectors have 1 to 4 components, got {len(flat)}")
        for item in flat:
            if not (isinstance(item, Expr) or is_number(item)):
                raise trace_error(f"vector components must be numbers, got {type(item).__name__}")
        self.items = tuple(flat)

    def __len__(self):
        return len(self.items)

    def __iter__(self):
        return iter(self.items)

    def __getitem__(self, i):
        return self.items[i]

    def __repr__(self):
        return f"vec{len(self)}{self.items!r}"

    def __bool__(self):
        raise trace_error("a vector was used as a Python bool; use dx.select per component")

    def map(self, fn) -> Vec:
        return Vec(*[fn(c) for c in self.items])

    def __getattr__(self, name: str):
        for letters in _SWIZZLE_SETS:
            if name and all(ch in letters for ch in name):
                picks = [letters.index(ch) for ch in name]
                if max(picks) >= len(self.items):
                    break
                values = [self.items[i] for i in picks]
                return values[0] if len(values) == 1 else Vec(*values)
        raise AttributeError(f"vec{len(self.items)} has no component or swizzle {name!r}")

    # componentwise arithmetic (`Arithmetic`): `binary` broadcasts a scalar over the components

    __hash__ = object.__hash__


def zip_vec(fn, *args) -> Vec:
    """Apply a scalar function componentwise; scalars broadcast, vector sizes must agree."""
    sizes = {len(a) for a in args if isinstance(a, Vec)}
    if len(sizes) > 1:
        raise trace_error(
            f"vector sizes differ: {sorted(sizes)}; componentwise ops need equal sizes"
        )
    n = sizes.pop()
    columns = [a.items if isinstance(a, Vec) else (a,) * n for a in args]
    return Vec(*[fn(*parts) for parts in zip(*columns, strict=True)])
