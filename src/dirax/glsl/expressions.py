# tree-sitter types every field child as optional; the grammar guarantees the fields read here
# mypy: disable-error-code="union-attr, arg-type"
"""GLSL expressions -> Python expressions over the DSL (part of `dirax.glsl.translate`).

Walks one tree-sitter expression node and returns its Python text, its GLSL type and whether
its value is known at import time (loop bounds must be). Types matter where GLSL and Python
disagree: int / int truncates, `*` with a matrix is a matrix product, `mix` with a bool
selects. Everything the importer cannot translate is recorded as an `Issue` (line, column,
what, what to do instead) and translation goes on, so one error lists them all.
"""

from __future__ import annotations

import keyword
import re
import warnings
from dataclasses import dataclass

import tree_sitter_glsl
from tree_sitter import Language, Node, Parser

with warnings.catch_warnings():  # tree-sitter-glsl 0.2 hands over its grammar as an int
    warnings.simplefilter("ignore", DeprecationWarning)
    _LANGUAGE = Language(tree_sitter_glsl.language())

# Python names an identifier must not take (the generated module's imports, Python's own).
RESERVED = frozenset({"dx", "gl", "p", "x", "y", "SIZE", "PARAMS", "None", "True", "False"})

UNARY_DSL = ("sin", "cos", "tan", "exp", "log", "sqrt", "abs", "sign", "floor", "fract")
BINARY_DSL = ("mod", "min", "max", "pow", "step")
SAME_TYPE_DSL = (*UNARY_DSL, *BINARY_DSL, "clamp", "smoothstep", "normalize")
# built-ins the runtime spells (name -> result type: None = that of the first argument)
RUNTIME: dict[str, str | None] = {
    "ceil": None,
    "trunc": None,
    "round": None,
    "exp2": None,
    "log2": None,
    "inversesqrt": None,
    "asin": None,
    "acos": None,
    "radians": None,
    "degrees": None,
    "reflect": None,
    "distance": "float",
    "dot": "float",
    "isnan": "bool",
    "isinf": "bool",
}
RUNTIME_NAMES = {"round": "round_"}
# what cannot be differentiated this way, and what to do instead
REFUSED_CALLS = {
    "texture": "textures are not traced; bake the texture into a function of the coordinates",
    "texture2D": "textures are not traced; bake the texture into a function of the coordinates",
    "textureLod": "textures are not traced; bake the texture into a function of the coordinates",
    "texelFetch": "textures are not traced; bake the texture into a function of the coordinates",
    "textureSize": "textures are not traced; write the size as a constant",
    "dFdx": "screen-space derivatives need the neighbouring pixels; compute the derivative "
    "analytically or use a fixed width (e.g. 1.0 / iResolution.y)",
    "dFdy": "screen-space derivatives need the neighbouring pixels; compute the derivative "
    "analytically or use a fixed width (e.g. 1.0 / iResolution.y)",
    "fwidth": "fwidth needs the neighbouring pixels; use a fixed width such as "
    "1.5 / iResolution.y for anti-aliasing",
}
SHADERTOY_CONSTANTS = {  # Shadertoy inputs without a meaning here: their values at rest
    "iMouse": ("gl.vec(4, 0.0)", "vec4"),
    "iFrame": ("0", "int"),
    "iTimeDelta": ("(1.0 / 60.0)", "float"),
    "iFrameRate": ("60.0", "float"),
    "iDate": ("gl.vec(4, 0.0)", "vec4"),
    "iSampleRate": ("44100.0", "float"),
}
_COMPARE = {"<", "<=", ">", ">=", "==", "!="}
_ARITH = {"+", "-", "*", "/", "%"}
_BITS = {"&", "|", "^", "<<", ">>"}


@dataclass(frozen=True)
class Issue:
    """One construct the importer refuses: where, what, and what to do instead."""

    line: int
    column: int
    what: str
    advice: str

    def __str__(self) -> str:
        return f"{self.line}:{self.column}: {self.what}: {self.advice}"


@dataclass(frozen=True)
class Value:
    """A translated expression: Python text, GLSL type, known at import time or not."""

    text: str
    type: str
    const: bool


@dataclass(frozen=True)
class Sym:
    """A GLSL name in scope: its Python name, its type, whether it is an import-time value."""

    py: str
    type: str
    const: bool


def vec_size(glsl_type: str) -> int:
    """1 for scalars, N for vecN / ivecN / bvecN, 0 for matrices and others."""
    match = re.fullmatch(r"[biu]?vec([234])", glsl_type)
    if match:
        return int(match.group(1))
    return 1 if glsl_type in ("float", "int", "uint", "bool") else 0


def is_int(glsl_type: str) -> bool:
    return glsl_type in ("int", "uint") or bool(re.fullmatch(r"[iu]vec[234]", glsl_type))


def is_bool(glsl_type: str) -> bool:
    return glsl_type == "bool" or glsl_type.startswith("bvec")


def python_name(name: str) -> str:
    """A GLSL identifier as a Python one (keywords and the module's own names get a '_')."""
    return name + "_" if keyword.iskeyword(name) or name in RESERVED else name


def number(text: str) -> Value:
    """A GLSL number literal: ints (decimal, hex, with u) and floats (with f, lf)."""
    raw = text.rstrip("uU")
    if re.fullmatch(r"0[xX][0-9a-fA-F]+", raw):
        return Value(str(int(raw, 16)), "uint" if raw != text else "int", True)
    if re.fullmatch(r"\d+", raw):
        return Value(str(int(raw, 8 if len(raw) > 1 and raw[0] == "0" else 10)), "int", True)
    value = float(text.rstrip("fFlL"))
    return Value(repr(value), "float", True)


def parse(source: str):
    """The tree-sitter tree of GLSL source."""
    return Parser(_LANGUAGE).parse(source.encode("utf-8"))


def parse_expression(text: str) -> Node:
    """The tree of one GLSL expression given as text (a #define's value, say)."""
    wrapper = f"void dirax_expression() {{ dirax_value = ({text}); }}"
    body = parse(wrapper).root_node.named_children[0].child_by_field_name("body")
    statement = [c for c in body.named_children if c.type != "comment"][0]
    return statement.named_children[0].child_by_field_name("right")


class ExpressionWriter:
    """Translates expressions; the statement writer supplies scope, emission and issues."""

    functions: dict  # name -> FunctionInfo (translate.py)
    issues: list[Issue]  # what was refused so far
    helpers: dict[str, str]  # dirax's export helpers the file defines -> the DSL function

    def lookup(self, name: str) -> Sym | None:
        raise NotImplementedError

    def emit(self, line: str, node: Node | None = None) -> None:
        raise NotImplementedError

    def fresh(self, stem: str) -> str:
        raise NotImplementedError

    def refuse(self, node: Node, what: str, advice: str) -> None:
        raise NotImplementedError

    def call_user(self, node: Node, name: str, args: list[Node]) -> Value:
        raise NotImplementedError

    # --- the dispatch ---------------------------------------------------------------------

    def expr(self, node: Node) -> Value:
        kind = node.type
        if kind == "parenthesized_expression":
            inner = [c for c in node.named_children if c.type != "comment"]
            if len(inner) != 1:
                return self._refused(node, "a comma expression", "write one expression")
            return self.expr(inner[0])
        method = getattr(self, "_" + kind, None)
        if method is None:
            return self._refused(node, f"the expression `{_text(node)}` ({kind})", _NO_RULE)
        return method(node)

    def expr_text(self, text: str, at: Node) -> Value:
        """Translate GLSL `text` as an expression; what it refuses is located at `at`."""
        issues = self.issues
        before = len(issues)
        value = self.expr(parse_expression(text))
        moved = [
            Issue(at.start_point[0] + 1, at.start_point[1] + 1, i.what, i.advice)
            for i in issues[before:]
        ]
        issues[before:] = moved
        return value

    def _cast_expression(self, node: Node) -> Value:
        """`(a * b) + (c)` read by the C-derived grammar as a cast of +(c) to the "type" a*b:
        GLSL has no such casts, so it is the sum (or difference) it looks like."""
        inner = node.child_by_field_name("type")
        value = node.child_by_field_name("value")
        if value is None or value.type != "unary_expression" or inner is None:
            return self._refused(
                node, f"the cast `{_text(node)}`", "use a constructor such as float(x)"
            )
        op = _text(value.child_by_field_name("operator"))
        if op not in ("+", "-"):
            return self._refused(
                node, f"the cast `{_text(node)}`", "use a constructor such as float(x)"
            )
        a = self.expr_text(_text(inner), node)
        b = self.expr(value.child_by_field_name("argument"))
        return Value(
            f"({_operand(a.text)} {op} {_operand(b.text)})",
            _wider(a.type, b.type),
            a.const and b.const,
        )

    def _refused(self, node: Node, what: str, advice: str) -> Value:
        self.refuse(node, what, advice)
        return Value("0.0", "float", True)

    def _number_literal(self, node: Node) -> Value:
        try:
            return number(_text(node))
        except ValueError:
            return self._refused(node, f"the number {_text(node)!r}", "write a decimal number")

    def _true(self, node: Node) -> Value:
        return Value("True", "bool", True)

    def _false(self, node: Node) -> Value:
        return Value("False", "bool", True)

    def _identifier(self, node: Node) -> Value:
        name = _text(node)
        sym = self.lookup(name)
        if sym is not None:
            return Value(sym.py, sym.type, sym.const)
        if name in SHADERTOY_CONSTANTS:
            text, glsl_type = SHADERTOY_CONSTANTS[name]
            return Value(text, glsl_type, True)
        if name == "discard":
            return self._refused(node, "discard", "return a background colour such as vec4(0.0)")
        if name.startswith("iChannel"):
            return self._refused(node, f"the texture input {name}", REFUSED_CALLS["texture"])
        return self._refused(node, f"the name {name!r} is not declared", "declare it first")

    def _field_expression(self, node: Node) -> Value:
        base = self.expr(node.child_by_field_name("argument"))
        field = _text(node.child_by_field_name("field"))
        size = vec_size(base.type)
        scalar = "bool" if is_bool(base.type) else "int" if is_int(base.type) else "float"
        out_type = (
            scalar
            if len(field) == 1
            else f"{scalar[0] if scalar != 'float' else ''}vec{len(field)}"
        )
        if size >= 2 and re.fullmatch(r"[xyzw]{1,4}|[rgba]{1,4}", field):
            return Value(f"{_operand(base.text)}.{field}", out_type, base.const)
        if re.fullmatch(r"[xyzw]{1,4}|[rgba]{1,4}|[stpq]{1,4}", field):
            return Value(f'gl.swizzle({base.text}, "{field}")', out_type, base.const)
        return self._refused(node, f"the field .{field}", "structs are not supported; use vectors")

    def _subscript_expression(self, node: Node) -> Value:
        base = self.expr(node.child_by_field_name("argument"))
        index_node = node.child_by_field_name("index") or node.named_children[-1]
        index = self.expr(index_node)
        if not index.const:
            return self._refused(
                node, "an index computed per pixel", "index with a constant or a loop counter"
            )
        if base.type.startswith("mat"):
            out_type = f"vec{base.type[3]}"
        else:
            out_type = "int" if is_int(base.type) else "bool" if is_bool(base.type) else "float"
        return Value(f"gl.component({base.text}, {index.text})", out_type, base.const)

    def _unary_expression(self, node: Node) -> Value:
        op = _text(node.child_by_field_name("operator"))
        arg = self.expr(node.child_by_field_name("argument"))
        if op == "!":
            return Value(f"gl.not_({arg.text})", "bool", arg.const)
        if op in ("-", "+", "~"):
            return Value(f"{op}{_operand(arg.text)}", arg.type, arg.const)
        return self._refused(node, f"the operator {op}", _NO_RULE)

    def _update_expression(self, node: Node) -> Value:
        return self._refused(
            node, f"`{_text(node)}` inside an expression", "write the ++/-- as its own statement"
        )

    def _assignment_expression(self, node: Node) -> Value:
        return self._refused(
            node, f"the assignment `{_text(node)}` inside an expression", "assign on its own line"
        )

    def _conditional_expression(self, node: Node) -> Value:
        cond = self.expr(node.child_by_field_name("condition"))
        a = self.expr(node.child_by_field_name("consequence"))
        b = self.expr(node.child_by_field_name("alternative"))
        return Value(f"gl.where({cond.text}, {a.text}, {b.text})", _wider(a.type, b.type), False)

    def _binary_expression(self, node: Node) -> Value:
        op = _text(node.child_by_field_name("operator"))
        a = self.expr(node.child_by_field_name("left"))
        b = self.expr(node.child_by_field_name("right"))
        const = a.const and b.const
        if op == "&&":
            return Value(f"gl.both({a.text}, {b.text})", "bool", const)
        if op == "||":
            return Value(f"gl.either({a.text}, {b.text})", "bool", const)
        if op == "^^":
            return Value(f"({_operand(a.text)} != {_operand(b.text)})", "bool", const)
        if op in _COMPARE:
            if vec_size(a.type) > 1 or vec_size(b.type) > 1:
                return self._refused(node, f"{op} on vectors", "compare their components")
            return Value(f"({_operand(a.text)} {op} {_operand(b.text)})", "bool", const)
        if op not in _ARITH | _BITS:
            return self._refused(node, f"the operator {op}", _NO_RULE)
        out_type = _arith_type(op, a.type, b.type)
        if op == "*" and (a.type.startswith("mat") or b.type.startswith("mat")):
            return Value(f"gl.mul({a.text}, {b.text})", out_type, const)
        if op == "/" and is_int(a.type) and is_int(b.type):
            return Value(f"gl.idiv({a.text}, {b.text})", out_type, const)
        return Value(f"({_operand(a.text)} {op} {_operand(b.text)})", out_type, const)

    def _call_expression(self, node: Node) -> Value:
        callee = node.child_by_field_name("function")
        name = _text(callee)
        args = [
            c for c in node.child_by_field_name("arguments").named_children if c.type != "comment"
        ]
        if name in REFUSED_CALLS:
            return self._refused(node, f"{name}(...)", REFUSED_CALLS[name])
        if name in self.functions:
            return self.call_user(node, name, args)
        values = [self.expr(a) for a in args]
        const = all(v.const for v in values)
        if name in self.helpers:
            return Value(
                f"{self.helpers[name]}({', '.join(v.text for v in values)})", values[0].type, const
            )
        out = self._builtin(name, values)
        if out is None:
            return self._refused(
                node,
                f"the function {name}(...)",
                "define it in the shader, or use a supported built-in",
            )
        text, out_type = out
        return Value(text, out_type, const)

    def _builtin(self, name: str, values: list[Value]) -> tuple[str, str] | None:
        texts = ", ".join(v.text for v in values)
        first = values[0].type if values else "float"
        constructor = re.fullmatch(r"([biu]?)vec([234])|mat([234])|float|int|uint|bool", name)
        if constructor:
            return _constructor(name, values), name if not name.startswith("u") else "int"
        if name in SAME_TYPE_DSL or name in ("length", "cross", "mix"):
            return _dsl_call(name, values, texts, first)
        if name == "atan":
            if len(values) == 1:
                return f"dx.atan2({values[0].text}, 1.0)", first
            return f"dx.atan2({texts})", first
        if name in RUNTIME:
            out_type = RUNTIME[name] or first
            if name == "isnan" or name == "isinf":
                out_type = "bool" if vec_size(first) == 1 else f"bvec{vec_size(first)}"
            return f"gl.{RUNTIME_NAMES.get(name, name)}({texts})", out_type
        if name == "uintBitsToFloat":
            return f"gl.uint_bits_to_float({texts})", "float"
        return None


_NO_RULE = "the importer has no rule for it; rewrite it with the supported subset (docs/glsl.md)"


def _dsl_call(name: str, values: list[Value], texts: str, first: str) -> tuple[str, str]:
    if name == "length":
        return f"dx.length({texts})", "float"
    if name == "cross":
        return f"dx.cross({texts})", "vec3"
    if name == "mix":
        if len(values) == 3 and is_bool(values[2].type):
            a, b, t = (v.text for v in values)
            return f"gl.where({t}, {b}, {a})", _wider(values[0].type, values[1].type)
        return f"dx.mix({texts})", _wider(values[0].type, values[1].type)
    if name == "clamp":
        return f"dx.clamp({texts})", first
    if name in ("smoothstep", "step"):
        return f"dx.{name}({texts})", values[-1].type
    return f"dx.{name}({texts})", _wider(*(v.type for v in values))


def _constructor(name: str, values: list[Value]) -> str:
    texts = ", ".join(v.text for v in values)
    if name in ("float", "int", "uint", "bool"):
        return f"gl.to_{'int' if name == 'uint' else name}({texts})"
    if name.startswith("mat"):
        return f"gl.mat({name[3]}, {texts})"
    n = int(name[-1])
    if name[0] == "b":
        return f"gl.vec_bool({n}, {texts})"
    sizes = [vec_size(v.type) for v in values]
    plain = all(s >= 1 for s in sizes) and not any(is_bool(v.type) for v in values)
    if plain and (sum(sizes) == n or (len(values) == 1 and sizes[0] == 1)):
        return f"dx.vec{n}({texts})"
    return f"gl.vec({n}, {texts})"


def _wider(*types: str) -> str:
    """The type of a componentwise result: a matrix or the longest vector; float over int."""
    for t in types:
        if t.startswith("mat"):
            return t
    sizes = [vec_size(t) for t in types]
    n = max(sizes) if sizes else 1
    if n > 1:
        return f"vec{n}"
    return "int" if types and all(is_int(t) for t in types) else "float"


def _arith_type(op: str, a: str, b: str) -> str:
    if op == "*" and a.startswith("mat") and vec_size(b) > 1:
        return b
    if op == "*" and b.startswith("mat") and vec_size(a) > 1:
        return a
    return _wider(a, b)


def _operand(text: str) -> str:
    """Text safe as an operand: names, calls and bracketed forms as they are, else (text)."""
    if re.fullmatch(r"[\w.]+", text) and not text.startswith("-"):
        return text
    if text.startswith("(") and _closes_at_end(text):
        return text
    if re.fullmatch(r"[\w.]+\(.*\)", text) and _closes_at_end(text[text.index("(") :]):
        return text
    return f"({text})"


def _closes_at_end(text: str) -> bool:
    """Whether the bracket opening `text` closes at its last character."""
    depth = 0
    for i, ch in enumerate(text):
        depth += ch in "(["
        depth -= ch in ")]"
        if depth == 0:
            return i == len(text) - 1
    return False


def _text(node: Node) -> str:
    return node.text.decode("utf-8", "replace") if node.text is not None else ""


text_of = _text
