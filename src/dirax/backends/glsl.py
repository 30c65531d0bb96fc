"""The GLSL backend, part 1: the op tables and the expression printer.

A backend: it lowers the graph it is given and never imports a transform. `print_body` walks
`graph.nodes` (sources before users) once and turns every node into a GLSL expression from the
table `CODE_FOR_OP` (op -> template over the operands `{0}`, `{1}`, ...). A node read more than
once, counting every place a template names it, becomes one variable; a node read once is
inlined into its user (up to `MAX_INLINE_DEPTH` levels, so expressions stay readable). Ops the
table lacks are collected and reported in one `UnsupportedOpError` (`common.check_supported`).

The meaning is that of `dirax.ir.semantics` (the NumPy definition), also where GLSL's built-ins
say something else or leave the result undefined: `pow` of negative bases and `0 ** 0`,
`atan2(0, 0)`, `sqrt`/`log` outside their domain (the `dx_*` helpers in `HELPERS`), `fract` as
x - floor(x) without the clamp some drivers apply, `mod` spelt out as a - b * floor(a / b), and
RANDOM as the same uint32 hash as `semantics.hash_uniform`. GLSL does not promise to produce or
propagate NaN, so where NumPy gives NaN the GL may give another value (`min`/`max` with a NaN
operand, for example). `dirax.backends.glsl_shader` wraps the body into whole shaders.
"""

from __future__ import annotations

import re
import string
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from dirax.backends.common import check_supported
from dirax.errors import UnsupportedOpError
from dirax.ir.graph import Graph
from dirax.ir.node import Node
from dirax.ir.ops import DType, Op
from dirax.ir.semantics import AXIS_PRIMES

# Bit patterns: GLSL ES 3.0 has no literal for infinity or NaN.
INF = "uintBitsToFloat(0x7f800000u)"
NAN = "uintBitsToFloat(0x7fc00000u)"
# A chain of single-use nodes deeper than this is cut by a variable.
MAX_INLINE_DEPTH = 24

TYPE_NAMES = {DType.FLOAT: "float", DType.BOOL: "bool"}

# op -> GLSL expression over its operands; fully parenthesised. Every op of the IR is either
# here, printed as a leaf by `_leaf`, or listed in UNSUPPORTED with the reason.
CODE_FOR_OP: dict[Op, str] = {
    Op.NEG: "(-{0})",
    Op.ADD: "({0} + {1})",
    Op.SUB: "({0} - {1})",
    Op.MUL: "({0} * {1})",
    Op.DIV: "({0} / {1})",
    Op.POW: "dx_pow({0}, {1})",
    Op.SQRT: "dx_sqrt({0})",
    Op.EXP: "exp({0})",
    Op.LOG: "dx_log({0})",
    Op.SIN: "sin({0})",
    Op.COS: "cos({0})",
    Op.TAN: "tan({0})",
    Op.ATAN2: "dx_atan2({0}, {1})",
    Op.ERF: "dx_erf({0})",
    Op.MIN: "min({0}, {1})",
    Op.MAX: "max({0}, {1})",
    Op.ABS: "abs({0})",
    Op.LT: "({0} < {1})",
    Op.LE: "({0} <= {1})",
    Op.GT: "({0} > {1})",
    Op.GE: "({0} >= {1})",
    Op.EQ: "({0} == {1})",
    Op.NE: "({0} != {1})",
    Op.AND: "({0} && {1})",
    Op.OR: "({0} || {1})",
    Op.NOT: "(!{0})",
    Op.SELECT: "({0} ? {1} : {2})",
    Op.FLOOR: "floor({0})",
    # x - floor(x), as semantics.py: GLSL's fract may be clamped below 1 by the driver
    Op.FRACT: "({0} - floor({0}))",
    # a - b * floor(a / b), the definition GLSL's mod states, spelt out so it is the one run
    Op.MOD: "({0} - {1} * floor({0} / {1}))",
    Op.SIGN: "sign({0})",
}
# Leaves printed by `_leaf`.
LEAVES = frozenset({Op.CONST, Op.AXIS, Op.PARAM, Op.RANDOM})
UNSUPPORTED = {
    Op.INPUT: "a per-sample field given by the caller; a shader has no such input",
    Op.NEIGHBOR: "the value at the neighbouring pixel (Aδ graphs); needs re-evaluation per pixel",
}
SUPPORTED = frozenset(CODE_FOR_OP) | LEAVES
GLSL_ADVICE = (
    "Export the program itself (its forward graph), not a gradient or other transform of it, "
    "and render those parts with backend='numpy' or 'jax'."
)

_FMIX = """highp uint dx_fmix32(highp uint h) {
    h ^= h >> 16u;
    h *= 0x85EBCA6Bu;
    h ^= h >> 13u;
    h *= 0xC2B2AE35u;
    return h ^ (h >> 16u);
}"""

# GLSL helper functions the templates call, by name, in the order they are emitted.
HELPERS: dict[str, str] = {
    "dx_pow": f"""// numpy's power: 0 ** 0 = 1; negative bases with integer exponents are real
float dx_pow(float a, float b) {{
    if (b == 0.0) return 1.0;
    if (a == 0.0) return b > 0.0 ? 0.0 : {INF};
    float m = pow(abs(a), b);
    if (a > 0.0) return m;
    if (floor(b) != b) return {NAN};
    return fract(b * 0.5) == 0.0 ? m : -m;
}}""",
    "dx_sqrt": f"""// numpy's sqrt: NaN below 0 (undefined in GLSL)
float dx_sqrt(float x) {{
    return x < 0.0 ? {NAN} : sqrt(x);
}}""",
    "dx_log": f"""// numpy's log: -inf at 0, NaN below 0 (undefined in GLSL)
float dx_log(float x) {{
    return x > 0.0 ? log(x) : (x == 0.0 ? -{INF} : {NAN});
}}""",
    "dx_atan2": """// numpy's arctan2: also defined at (0, 0): +-0 for x = +0, +-pi for x = -0
float dx_atan2(float y, float x) {
    if (x != 0.0 || y != 0.0) return atan(y, x);
    float s = (floatBitsToUint(y) >> 31u) != 0u ? -1.0 : 1.0;
    return (floatBitsToUint(x) >> 31u) != 0u ? s * 3.14159265358979 : s * 0.0;
}""",
    "dx_erf": """// erf by Abramowitz & Stegun 7.1.26 (|error| < 1.5e-7, float32 precision)
float dx_erf(float x) {
    float t = 1.0 / (1.0 + 0.3275911 * abs(x));
    float p = t * (0.254829592 + t * (-0.284496736 + t * (1.421413741
        + t * (-1.453152027 + t * 1.061405429))));
    return sign(x) * (1.0 - p * exp(-x * x));
}""",
    "dx_random": _FMIX
    + f"""
// dirax's counter-based hash (semantics.hash_uniform): uniform in [0, 1) from the pixel index
float dx_random(highp uint stream, highp uvec2 index) {{
    highp uint h = dx_fmix32(DX_SEED * 0x9E3779B9u + stream);
    h = dx_fmix32(h ^ (index.x * 0x{AXIS_PRIMES[0]:08X}u));
    h = dx_fmix32(h ^ (index.y * 0x{AXIS_PRIMES[1]:08X}u));
    return float(h >> 8u) * 5.9604644775390625e-08;
}}""",
}
_CALL = re.compile(r"\b(dx_\w+)\(")


def float_literal(value: float) -> str:
    """`value` rounded to float32 as a GLSL ES literal (always with a '.' or an exponent);
    negative numbers in parentheses, inf and NaN through their bit patterns."""
    with np.errstate(over="ignore"):  # beyond float32: inf, as the other backends
        v = np.float32(value)
    if np.isnan(v):
        return NAN
    if np.isinf(v):
        return INF if v > 0 else f"(-{INF})"
    text = str(abs(v))  # numpy's shortest text that reads back as this float32
    if "." not in text and "e" not in text:
        text += ".0"
    return f"(-{text})" if np.signbit(v) else text


def literal(value: float | bool) -> str:
    if isinstance(value, bool | np.bool_):
        return "true" if value else "false"
    return float_literal(value)


def _fields(template: str) -> Counter:
    """How often each operand index appears in a template."""
    return Counter(int(f) for _, f, _, _ in string.Formatter().parse(template) if f is not None)


@dataclass(frozen=True)
class Body:
    """The printed program: statements, one expression per output, the helpers it calls."""

    lines: tuple[str, ...]
    outputs: tuple[str, ...]
    helpers: tuple[str, ...]
    uses_random: bool


def check_glsl(graph: Graph) -> None:
    """Raise one UnsupportedOpError naming every op of `graph` GLSL cannot print."""
    if len(graph.axes) != 2:
        raise UnsupportedOpError(
            f"GLSL export draws images over two axes (x, y); program {graph.name!r} has axes "
            f"{graph.axes}: render it with the NumPy or JAX backend instead (audio programs "
            "over t: `.render(samples=, rate=)`)"
        )
    check_supported(
        graph,
        SUPPORTED,
        "glsl",
        subject="GLSL",
        verb="print",
        reason=lambda op: UNSUPPORTED.get(op, "no GLSL rule yet"),
        advice=GLSL_ADVICE,
    )


def print_body(graph: Graph, param_ref: Callable[[str, int], str]) -> Body:
    """Every node of `graph` as GLSL. Axis 0 reads `pos.x`, axis 1 `pos.y`, RANDOM `index`;
    `param_ref(name, component)` spells a parameter's component."""
    check_glsl(graph)
    uses: Counter = Counter(o.id for o in graph.outputs)
    for node in graph.nodes:
        if node.src:
            for k, count in _fields(CODE_FOR_OP[node.op]).items():
                uses[node.src[k].id] += count
    exprs: dict[int, str] = {}
    depth: dict[int, int] = {}
    lines: list[str] = []
    for node in _trace_order(graph):
        if not node.src:
            exprs[node.id], depth[node.id] = _leaf(node, param_ref), 0
            if node.op is not Op.RANDOM or uses[node.id] < 2:
                continue
        else:
            expr = CODE_FOR_OP[node.op].format(*[exprs[s.id] for s in node.src])
            exprs[node.id] = expr
            depth[node.id] = 1 + max(depth[s.id] for s in node.src)
            if uses[node.id] < 2 and depth[node.id] <= MAX_INLINE_DEPTH:
                continue
        name = f"v{node.id}"
        where = f"  // {_where(node)}" if node.loc is not None else ""
        lines.append(f"{TYPE_NAMES[node.dtype]} {name} = {exprs[node.id]};{where}")
        exprs[node.id], depth[node.id] = name, 0
    outputs = tuple(
        f"float({exprs[o.id]})" if o.dtype is DType.BOOL else exprs[o.id] for o in graph.outputs
    )
    text = "\n".join([*lines, *outputs])
    called = set(_CALL.findall(text))
    helpers = tuple(source for name, source in HELPERS.items() if name in called)
    return Body(tuple(lines), outputs, helpers, any(n.op is Op.RANDOM for n in graph.nodes))


def _trace_order(graph: Graph) -> tuple[Node, ...]:
    """`graph.nodes` in the order the program created them (node ids), which reads like the
    program, when that order has sources before users (a builder's always does)."""
    by_id = tuple(sorted(graph.nodes, key=lambda n: n.id))
    if all(s.id < n.id for n in by_id for s in n.src):
        return by_id
    return graph.nodes


def _leaf(node: Node, param_ref: Callable[[str, int], str]) -> str:
    if node.op is Op.CONST:
        return literal(node.arg)
    if node.op is Op.AXIS:
        return ("pos.x", "pos.y")[node.arg]
    if node.op is Op.PARAM:
        return param_ref(*node.arg)
    if node.op is Op.RANDOM:
        return f"dx_random({int(node.arg)}u, index)"
    raise AssertionError(node.op)


def _where(node: Node) -> str:
    loc = node.loc
    assert loc is not None  # printed only for nodes that carry a location
    name = loc.file.replace("\\", "/").rsplit("/", 1)[-1]
    text = " ".join(f"{name}:{loc.line}".split())  # one line of ASCII, as WebGL wants
    return text.encode("ascii", "backslashreplace").decode("ascii")
