"""The DSL's functions: select, math, shader helpers (mix, smoothstep, ...), vectors, random.

Each either records one primitive op or is sugar written in terms of primitives, so the
transforms only ever see the ops of `dirax.ir.ops`. All work componentwise on vectors, and on
plain numbers they compute the value directly.
"""

from __future__ import annotations

from dirax.dsl.trace import active_trace, builtin, trace_error, user_location
from dirax.dsl.values import Expr, Vec, as_node, binary, is_number, power, unary, zip_vec
from dirax.ir.ops import DType, Op


def _binary(op: Op, a, b):
    out = binary(op, a, b)
    if out is NotImplemented:
        raise trace_error(
            f"{op.name.lower()} takes numbers, traced values or vectors; "
            f"got {type(a).__name__} and {type(b).__name__}"
        )
    return out


def _check_scalar(x, what: str):
    if not (isinstance(x, Expr | Vec) or is_number(x)):
        raise trace_error(f"{what} takes numbers, traced values or vectors; got {type(x).__name__}")


def _unary(op: Op):
    def fn(x):
        _check_scalar(x, op.name.lower())
        return unary(op, x)

    fn.__name__ = op.name.lower()
    fn.__doc__ = f"Componentwise {op.name.lower()}(x)."
    return fn


sqrt = _unary(Op.SQRT)
exp = _unary(Op.EXP)
log = _unary(Op.LOG)
sin = _unary(Op.SIN)
cos = _unary(Op.COS)
tan = _unary(Op.TAN)
floor = _unary(Op.FLOOR)
fract = _unary(Op.FRACT)
sign = _unary(Op.SIGN)
abs = _unary(Op.ABS)  # noqa: A001 - the DSL mirrors GLSL's names


def min(a, b):  # noqa: A001
    """Componentwise minimum (continuous, C0: differentiated like AD)."""
    return _binary(Op.MIN, a, b)


def max(a, b):  # noqa: A001
    """Componentwise maximum (continuous, C0: differentiated like AD)."""
    return _binary(Op.MAX, a, b)


def atan2(y, x):
    """The angle of (x, y) in (-pi, pi], as in NumPy (GLSL's atan(y, x))."""
    return _binary(Op.ATAN2, y, x)


def mod(a, b):
    """a - b * floor(a / b): GLSL's mod, whose result has the sign of b."""
    return _binary(Op.MOD, a, b)


def pow(base, exponent):  # noqa: A001
    """base ** exponent; the exponent may be traced."""
    if is_number(exponent):
        return power(base, exponent)
    return _binary(Op.POW, base, exponent)


@builtin
def clamp(x, lo, hi):
    """min(max(x, lo), hi)."""
    return min(max(x, lo), hi)


@builtin
def mix(a, b, t):
    """Linear blend a + (b - a) * t (GLSL's mix)."""
    return a + (b - a) * t


@builtin
def step(edge, x):
    """1 where x >= edge, else 0 (GLSL's step): a jump, so discontinuous."""
    return select(x >= edge, 1.0, 0.0)


@builtin
def smoothstep(e0, e1, x):
    """Hermite ramp from 0 at e0 to 1 at e1 (GLSL's smoothstep)."""
    t = clamp((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def select(cond, a, b):
    """`a` where `cond` holds, else `b`: the DSL's if/else. Vectors select componentwise."""
    if isinstance(cond, Vec) or isinstance(a, Vec) or isinstance(b, Vec):
        return zip_vec(select, cond, a, b)
    if is_number(cond) and not isinstance(cond, Expr):
        return a if bool(cond) else b
    if not isinstance(cond, Expr):
        raise trace_error(f"select's condition must be a comparison, got {type(cond).__name__}")
    if not cond.is_bool:
        raise trace_error("select's condition is a number; write a comparison such as v > 0")
    trace = cond.trace
    want = DType.BOOL if all(isinstance(v, Expr) and v.is_bool for v in (a, b)) else DType.FLOAT
    nodes = (cond.node, as_node(a, trace, want), as_node(b, trace, want))
    return Expr(trace.builder.node(Op.SELECT, *nodes, loc=user_location()), trace)


@builtin
def pick(items, index):
    """items[index] for a traced, integer-valued index (e.g. dx.floor(x)): the DSL's gather.

    The IR has no indexing by a traced value, so this is the chain
    select(index == 0, items[0], select(index == 1, items[1], ... items[n-1])): an index
    outside 0..n-1 gives the last item. A built-in, so a program trace logs only its result."""
    items = list(items)
    if not items:
        raise trace_error("dx.pick needs at least one item")
    out = items[-1]
    for k in range(len(items) - 2, -1, -1):
        out = select(index == k, items[k], out)
    return out


# --- vectors -----------------------------------------------------------------------------------


def _vec(n: int):
    def make(*items):
        if len(items) == 1 and not isinstance(items[0], Vec):
            items = items * n  # vec3(0.5) fills every component, as in GLSL
        v = Vec(*items)
        if len(v) != n:
            raise trace_error(f"vec{n} needs {n} components, got {len(v)}")
        return v

    make.__name__ = f"vec{n}"
    make.__doc__ = f"A {n}-component vector; vec{n}(s) repeats s."
    return make


vec2, vec3, vec4 = _vec(2), _vec(3), _vec(4)


def _as_vec(v, what: str) -> Vec:
    if not isinstance(v, Vec):
        raise trace_error(f"{what} takes vectors, got {type(v).__name__}")
    return v


@builtin
def dot(a, b):
    """Sum of componentwise products."""
    a, b = _as_vec(a, "dot"), _as_vec(b, "dot")
    products = (a * b).items
    total = products[0]
    for p in products[1:]:
        total = total + p
    return total


@builtin
def length(v):
    """Euclidean length sqrt(dot(v, v)); a scalar's length is its absolute value."""
    if not isinstance(v, Vec):
        return abs(v)
    return sqrt(dot(v, v))


@builtin
def normalize(v):
    """v / length(v)."""
    return _as_vec(v, "normalize") / length(v)


@builtin
def cross(a, b):
    """The cross product of two vec3."""
    a, b = _as_vec(a, "cross"), _as_vec(b, "cross")
    if len(a) != 3 or len(b) != 3:
        raise trace_error("cross takes two vec3")
    return Vec(
        a.y * b.z - a.z * b.y,
        a.z * b.x - a.x * b.z,
        a.x * b.y - a.y * b.x,
    )


def random(stream: int | None = None):
    """A uniform number in [0, 1) per sample, independent across samples and streams.

    The numbers are a fixed function of (sample index, stream, seed); the seed is given when
    the program is run (`render(..., seed=...)`), so the same seed gives the same image.
    Without `stream`, each call takes the next unused stream; streams from 2**20 up are
    reserved for dirax's own random variables.
    """
    trace = active_trace("dx.random()")
    if stream is None:
        stream = trace.next_stream
        trace.next_stream += 1
    elif not isinstance(stream, int) or stream < 0:
        raise trace_error(f"random streams are integers >= 0, got {stream!r}")
    elif stream < RESERVED_STREAMS and stream >= trace.next_stream:
        trace.next_stream = stream + 1  # later automatic streams never reuse this one
    return Expr(trace.builder.leaf(Op.RANDOM, stream, loc=user_location()), trace)


RESERVED_STREAMS = 2**20  # streams from here up belong to dirax's random variables


__all__ = [
    "abs",
    "atan2",
    "clamp",
    "cos",
    "cross",
    "dot",
    "exp",
    "floor",
    "fract",
    "length",
    "log",
    "max",
    "min",
    "mix",
    "mod",
    "normalize",
    "pick",
    "pow",
    "random",
    "select",
    "sign",
    "sin",
    "smoothstep",
    "sqrt",
    "step",
    "tan",
    "vec2",
    "vec3",
    "vec4",
]
