"""GLSL's meaning over DSL values: what an imported program calls besides `dirax` itself.

Sits above the DSL (apps layer): the Python that `dirax.glsl.translate` writes calls these
helpers, which call the DSL, so an imported shader traces to the same IR a hand-written
program would. GLSL's control flow is traced, not run: both sides of an `if` are traced and
an assignment under a condition becomes `where(cond, new, old)` (the DSL's `select`); a
`break` or an early `return` clears a mask instead of leaving. On plain Python values (a loop
counter, a constant) every helper computes at import time, so constant conditions cost nothing.

Matrices are column-major as in GLSL: `Mat.columns[j]` is column j, `m * v` is
sum_j v[j] * column_j, `v * m` is (dot(v, column_j))_j.
"""

from __future__ import annotations

import math

import numpy as np

import dirax as dx
from dirax.dsl.values import Expr, Vec
from dirax.errors import TraceError

# --- conditions ---------------------------------------------------------------------------------


def is_const(value) -> bool:
    """A value known at import time (a Python or NumPy number or bool)."""
    return isinstance(value, bool | int | float | np.number | np.bool_)


def both(*conditions):
    """a && b && ...; None stands for "always" (no enclosing condition)."""
    out = None
    for c in conditions:
        if c is None or (is_const(c) and bool(c)):
            continue
        if is_const(c):
            return False
        out = c if out is None or out is True else out & c
    return True if out is None else out


def either(a, b):
    """a || b."""
    if is_const(a):
        return True if bool(a) else b
    if is_const(b):
        return True if bool(b) else a
    return a | b


def not_(a):
    """!a."""
    return (not bool(a)) if is_const(a) else ~a


def where(cond, new, old):
    """`new` where `cond` holds, else `old`: an assignment under a traced condition; also ?:."""
    if cond is None or (is_const(cond) and bool(cond)):
        return new
    if is_const(cond):
        return old
    if isinstance(new, Mat) or isinstance(old, Mat):
        pairs = zip(as_mat(new).columns, as_mat(old).columns, strict=True)
        return Mat(tuple(where(cond, a, b) for a, b in pairs))
    if isinstance(cond, Vec):  # mix(a, b, bvec) picks per component
        return dx.select(cond, new, old)
    if _is_boolean(new) and _is_boolean(old):
        return _select_bool(cond, new, old)
    if isinstance(new, Vec) or isinstance(old, Vec):
        n = len(new) if isinstance(new, Vec) else len(old)
        a = new if isinstance(new, Vec) else Vec(*(new,) * n)
        b = old if isinstance(old, Vec) else Vec(*(old,) * n)
        return Vec(*(dx.select(cond, u, v) for u, v in zip(a, b, strict=True)))
    return dx.select(cond, new, old)


def _is_boolean(value) -> bool:
    return isinstance(value, bool | np.bool_) or (isinstance(value, Expr) and value.is_bool)


def _select_bool(cond, a, b):
    """cond ? a : b on booleans, staying boolean: (cond && a) || (!cond && b)."""
    if is_const(a) and is_const(b):
        return a if bool(a) == bool(b) else (cond if bool(a) else not_(cond))
    if is_const(a):
        return either(cond, b) if bool(a) else both(not_(cond), b)
    if is_const(b):
        return either(not_(cond), a) if bool(b) else both(cond, a)
    return dx.select(cond, a, b)


# --- vectors, swizzles, conversions ------------------------------------------------------------

_SETS = ("xyzw", "rgba", "stpq")


def _picks(name: str) -> list[int]:
    for letters in _SETS:
        if all(ch in letters for ch in name):
            return [letters.index(ch) for ch in name]
    raise TraceError(f"{name!r} is not a swizzle (letters of xyzw, rgba or stpq)")


def swizzle(v, name: str):
    """v.xy, v.bgr, v.s: components by letter; a scalar's .x is itself."""
    items = v.items if isinstance(v, Vec) else (v,)
    values = [items[i] for i in _picks(name)]
    return values[0] if len(values) == 1 else Vec(*values)


def with_swizzle(v, name: str, value):
    """v with the components `name` names replaced by `value` (GLSL's `v.xz = ...`)."""
    items = list(v.items) if isinstance(v, Vec) else [v]
    picks = _picks(name)
    values = value.items if isinstance(value, Vec) else (value,) * len(picks)
    for i, item in zip(picks, values, strict=True):
        items[i] = item
    return Vec(*items) if isinstance(v, Vec) else items[0]


def component(v, index):
    """v[i] for an import-time index: a vector's component or a matrix's column."""
    if isinstance(v, Mat):
        return v.columns[int(index)]
    return v.items[int(index)] if isinstance(v, Vec) else v


def with_component(v, index, value):
    if isinstance(v, Mat):
        columns = list(v.columns)
        columns[int(index)] = value
        return Mat(tuple(columns))
    items = list(v.items)
    items[int(index)] = value
    return Vec(*items)


def _flat(args) -> list:
    out: list = []
    for a in args:
        if isinstance(a, Mat):
            for column in a.columns:
                out.extend(column.items)
        elif isinstance(a, Vec):
            out.extend(a.items)
        else:
            out.append(a)
    return out


def vec(n: int, *args):
    """GLSL's vecN(...): one scalar fills every component; longer inputs are cut to n."""
    if len(args) == 1 and not isinstance(args[0], Vec | Mat):
        return Vec(*(to_float(args[0]),) * n)
    items = _flat(args)
    if len(items) < n:
        raise TraceError(f"vec{n}(...) got {len(items)} components, needs {n}")
    return Vec(*(to_float(v) for v in items[:n]))


def to_float(x):
    if isinstance(x, Vec):
        return x.map(to_float)
    if is_const(x):
        return float(x)
    return dx.select(x, 1.0, 0.0) if isinstance(x, Expr) and x.is_bool else x


def to_int(x):
    """int(x): towards zero."""
    if isinstance(x, Vec):
        return x.map(to_int)
    if is_const(x):
        return int(x)
    return dx.sign(x) * dx.floor(dx.abs(x))


def to_bool(x):
    if is_const(x):
        return bool(x)
    return x if isinstance(x, Expr) and x.is_bool else x != 0.0


def idiv(a, b):
    """Integer division, towards zero as GLSL's int / int."""
    if is_const(a) and is_const(b):
        q = abs(int(a)) // abs(int(b))
        return q if (a >= 0) == (b >= 0) else -q
    return to_int(a / b)


def uint_bits_to_float(bits):
    """uintBitsToFloat of an import-time constant (the way exports spell inf and NaN)."""
    if not is_const(bits):
        raise TraceError("uintBitsToFloat takes a constant here")
    return float(np.array([int(bits)], dtype=np.uint32).view(np.float32)[0])


# --- matrices -----------------------------------------------------------------------------------


class Mat:
    """A mat2/mat3/mat4: a tuple of column vectors."""

    __slots__ = ("columns",)

    def __init__(self, columns):
        self.columns = tuple(columns)

    def __len__(self):
        return len(self.columns)

    def _rows(self):
        return [Vec(*(c.items[i] for c in self.columns)) for i in range(len(self.columns[0]))]

    def __mul__(self, other):
        return mul(self, other)

    def __rmul__(self, other):
        return mul(other, self)

    def __add__(self, other):
        return _columnwise(lambda a, b: a + b, self, other)

    __radd__ = __add__

    def __sub__(self, other):
        return _columnwise(lambda a, b: a - b, self, other)

    def __rsub__(self, other):
        return _columnwise(lambda a, b: b - a, self, other)

    def __truediv__(self, other):
        return _columnwise(lambda a, b: a / b, self, other)

    def __neg__(self):
        return Mat(tuple(-c for c in self.columns))


def as_mat(m) -> Mat:
    if not isinstance(m, Mat):
        raise TraceError(f"expected a matrix, got {type(m).__name__}")
    return m


def _columnwise(fn, a, b) -> Mat:
    if isinstance(b, Mat):
        if not isinstance(a, Mat):
            return Mat(tuple(fn(a, c) for c in b.columns))
        return Mat(tuple(fn(x, y) for x, y in zip(a.columns, b.columns, strict=True)))
    return Mat(tuple(fn(c, b) for c in a.columns))


def _dot(a: Vec, b: Vec):
    total = 0.0
    for u, v in zip(a.items, b.items, strict=True):
        total = total + u * v
    return total


def mul(a, b):
    """GLSL's `*`: matrix products where a matrix is involved, else componentwise."""
    if isinstance(a, Mat) and isinstance(b, Mat):  # (AB)_j = A * column_j(B)
        return Mat(tuple(mul(a, c) for c in b.columns))
    if isinstance(a, Mat) and isinstance(b, Vec):  # A v = sum_j v_j column_j
        total = a.columns[0] * b.items[0]
        for column, weight in zip(a.columns[1:], b.items[1:], strict=True):
            total = total + column * weight
        return total
    if isinstance(a, Vec) and isinstance(b, Mat):  # v A = (v . column_j)_j
        return Vec(*(_dot(a, c) for c in b.columns))
    if isinstance(a, Mat) or isinstance(b, Mat):
        return _columnwise(lambda x, y: x * y, a, b)
    return a * b


def mat(n: int, *args) -> Mat:
    """GLSL's matN(...): a scalar on the diagonal, a matrix's top-left, or n*n values by column."""
    if len(args) == 1 and not isinstance(args[0], Vec | Mat):
        s = to_float(args[0])
        return Mat(tuple(Vec(*(s if i == j else 0.0 for i in range(n))) for j in range(n)))
    if len(args) == 1 and isinstance(args[0], Mat):
        src = args[0]
        return Mat(
            tuple(Vec(*(_entry(src, j, i, float(i == j)) for i in range(n))) for j in range(n))
        )
    items = [to_float(v) for v in _flat(args)]
    if len(items) != n * n:
        raise TraceError(f"mat{n}(...) needs 1 or {n * n} values, got {len(items)}")
    return Mat(tuple(Vec(*items[j * n : (j + 1) * n]) for j in range(n)))


def _entry(m: Mat, column: int, row: int, fallback: float):
    if column < len(m.columns) and row < len(m.columns[column]):
        return m.columns[column].items[row]
    return fallback


# --- built-ins ----------------------------------------------------------------------------------


def atan(y, x=None):
    """atan(y_over_x) or atan(y, x) = the angle of (x, y)."""
    return dx.atan2(y, 1.0 if x is None else x)


def ceil(x):
    return -dx.floor(-x)


def trunc(x):
    return dx.sign(x) * dx.floor(dx.abs(x))


def round_(x):
    return dx.floor(x + 0.5)


def exp2(x):
    return dx.exp(x * math.log(2.0))


def log2(x):
    return dx.log(x) * (1.0 / math.log(2.0))


def inversesqrt(x):
    return 1.0 / dx.sqrt(x)


def asin(x):
    return dx.atan2(x, dx.sqrt(1.0 - x * x))


def acos(x):
    return dx.atan2(dx.sqrt(1.0 - x * x), x)


def radians(x):
    return x * (math.pi / 180.0)


def degrees(x):
    return x * (180.0 / math.pi)


def dot(a, b):
    return _dot(a, b) if isinstance(a, Vec) else a * b


def distance(a, b):
    return dx.length(a - b)


def reflect(i, n):
    """I - 2 dot(N, I) N."""
    return i - n * (2.0 * dot(n, i))


def mix(a, b, t):
    """a + (b - a) t, or a per-component pick where t is a bool vector."""
    is_bool = isinstance(t, Expr) and t.is_bool
    if is_bool or (isinstance(t, Vec) and any(isinstance(c, Expr) and c.is_bool for c in t)):
        return where(t, b, a)
    return dx.mix(a, b, t)


def isnan(x):
    if isinstance(x, Vec):
        return x.map(isnan)
    return bool(math.isnan(x)) if is_const(x) else x != x


def isinf(x):
    if isinstance(x, Vec):
        return x.map(isinf)
    return bool(math.isinf(x)) if is_const(x) else dx.abs(x) == math.inf


def clamp(x, lo, hi):
    return dx.clamp(x, lo, hi)


def loop_values(start, op: str, bound, step, is_float: bool, limit: int = 4096):
    """The values a `for` counter takes, computed at import time (float32 for float counters,
    as the GPU counts), refusing more than `limit` iterations."""
    for value in (start, bound, step):
        if not is_const(value):
            raise TraceError("a for loop's bounds must be known at import time")
    tests = {
        "<": lambda a: a < bound,
        "<=": lambda a: a <= bound,
        ">": lambda a: a > bound,
        ">=": lambda a: a >= bound,
        "!=": lambda a: a != bound,
    }
    keep_going = tests[op]
    value = np.float32(start) if is_float else int(start)
    count = 0
    while keep_going(value):
        count += 1
        if count > limit:
            raise TraceError(f"a for loop runs more than {limit} iterations; lower its bound")
        yield float(value) if is_float else value
        value = np.float32(value + np.float32(step)) if is_float else value + int(step)


def vec_bool(n: int, *args):
    """bvecN(...)."""
    items = _flat(args)
    items = items * n if len(items) == 1 else items
    return Vec(*(to_bool(v) for v in items[:n]))


def default(value):
    """A parameter's default from a constant GLSL value: a float or a tuple of floats."""
    if isinstance(value, Vec):
        return tuple(float(v) for v in value.items)
    return float(value)


def around(value) -> tuple[float, float]:
    """(lo, hi) for a parameter named without a range: value +- max(|value|, 1)."""
    values = value if isinstance(value, tuple) else (value,)
    spread = max([1.0, *(abs(v) for v in values)])
    return (min(values) - spread, max(values) + spread)


def displayed(color):
    """dirax's export wrapper `dx_display` (NaN -> 0, clamped to [0, 1]) is what `dirax
    render` does when it writes an image, so the imported program leaves it to dirax."""
    return color
