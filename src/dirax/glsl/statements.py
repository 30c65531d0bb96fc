# tree-sitter types every field child as optional; the grammar guarantees the fields read here
# mypy: disable-error-code="union-attr, arg-type, list-item"
"""GLSL statements -> Python statements over the DSL (part of `dirax.glsl.translate`).

Control flow on traced values is traced, not run. The writer keeps the condition under which
the current statement runs as a list of *factors* (Python names of traced bools): the
conditions of the enclosing `if`s, `live` (no `return` taken yet) and a loop's `alive` (no
`break` yet) and `going` (no `continue` this iteration). An assignment to a variable from
outside the condition becomes `v = gl.where(mask, new, v)` with mask = the factors' AND; a
declaration needs none (the name is new). `return e` under a mask is `ret = where(mask, e,
ret); live = live && !mask`; `break` and `continue` clear `alive` / `going` the same way.
`for` loops with import-time bounds become Python `for` loops, which unroll while tracing.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from tree_sitter import Node

from dirax.glsl.expressions import ExpressionWriter, Issue, Sym, is_int, python_name, text_of

ZERO = {"float": "0.0", "int": "0", "uint": "0", "bool": "False"}
_UPDATE = {"++": "+", "--": "-"}
_LOOP_ADVICE = (
    "write the loop as for (int i = A; i < B; i++) with A and B constants (#define, const or "
    "literals), and leave it early with break"
)


def zero_of(glsl_type: str) -> str:
    if glsl_type in ZERO:
        return ZERO[glsl_type]
    if glsl_type.startswith("mat"):
        return f"gl.mat({glsl_type[3]}, 0.0)"
    return f"gl.vec({glsl_type[-1]}, 0.0)"


@dataclass
class Param:
    """One parameter of a user function: name, type and qualifier (in, out, inout)."""

    name: str
    type: str
    qualifier: str


@dataclass
class FunctionInfo:
    name: str
    py: str
    type: str
    params: list[Param]
    node: Node
    calls: set[str] = field(default_factory=set)

    @property
    def outs(self) -> list[int]:
        return [i for i, p in enumerate(self.params) if p.qualifier in ("out", "inout")]


@dataclass
class Mask:
    """The factors of the current condition; `dirty` names the ones that may be false."""

    factors: list[str] = field(default_factory=list)
    cached: str | None = None


def _named(node: Node) -> list[Node]:
    return [c for c in node.named_children if c.type != "comment"]


def contains(node: Node, kinds: tuple[str, ...], stop: tuple[str, ...] = ()) -> bool:
    """Whether a node of `kinds` lies under `node` (not looking inside `stop` kinds)."""
    stack = list(node.children)
    while stack:
        n = stack.pop()
        if n.type in kinds:
            return True
        if n.type not in stop:
            stack.extend(n.children)
    return False


class StatementWriter(ExpressionWriter):
    """Writes one function body: scopes, the mask, returns, loops. See the module docstring."""

    def __init__(
        self, source_lines: list[str], functions: dict, globals_: dict[str, Sym], helpers=None
    ):
        self.source_lines = source_lines
        self.functions = functions
        self.helpers: dict[str, str] = helpers or {}
        self.globals = globals_
        self.issues: list = []
        self.lines: list[str] = []
        self.indent = 1
        self.scopes: list[dict[str, Sym]] = []
        self.taken: set[str] = set()
        self.counter = 0
        self.factors: list[str] = []  # conditions of the enclosing ifs
        self.flags: list[str] = []  # live, and each enclosing loop's alive / going
        self.dirty: set[str] = set()  # the flags that may be false at this point
        self.final_return: str | None = None
        self.mask_cache: dict[tuple[str, ...], str] = {}
        self.assigned_globals: set[str] = set()
        self.commented: set[int] = set()
        self.returns: tuple[str, str] | None = None  # (ret name, type) with early returns
        self.loops: list[tuple[str | None, str | None]] = []  # (alive, going) per loop

    # --- services the expression writer asks for ------------------------------------------

    def lookup(self, name: str) -> Sym | None:
        for scope in reversed(self.scopes):
            if name in scope:
                return scope[name]
        return self.globals.get(name)

    def declare(self, name: str, glsl_type: str, const: bool = False) -> str:
        """A Python name for a new GLSL local, renamed where it would shadow another."""
        py = python_name(name)
        stem, k = py, 2
        while py in self.taken or py in {s.py for s in self.globals.values()}:
            py, k = f"{stem}_{k}", k + 1
        self.taken.add(py)
        self.scopes[-1][name] = Sym(py, glsl_type, const)
        return py

    def fresh(self, stem: str) -> str:
        self.counter += 1
        name = f"{stem}{self.counter}"
        self.taken.add(name)
        return name

    def emit(self, line: str, node: Node | None = None) -> None:
        comment = ""
        if node is not None:
            row = node.start_point[0]
            if row not in self.commented:
                self.commented.add(row)
                comment = f"  # {row + 1}: {self.source_lines[row].strip()}"
        self.lines.append("    " * self.indent + line + comment)

    def refuse(self, node: Node, what: str, advice: str) -> None:
        line, column = node.start_point[0] + 1, node.start_point[1] + 1
        self.issues.append(Issue(line, column, what, advice))

    # --- the mask ---------------------------------------------------------------------------

    def mask(self) -> str | None:
        """A Python name (or None: always) for the AND of the current factors: the flags
        that may be false by now, then the enclosing conditions."""
        factors = [f for f in self.flags if f in self.dirty] + self.factors
        if not factors:
            return None
        if len(factors) == 1:
            return factors[0]
        key = tuple(factors)
        if key not in self.mask_cache:
            name = self.fresh("m")
            self.emit(f"{name} = gl.both({', '.join(factors)})")
            self.mask_cache[key] = name
        return self.mask_cache[key]

    def forget_masks(self) -> None:
        """A factor changed (a return, break or continue): recompute the masks built on it."""
        self.mask_cache.clear()

    def assign(self, py: str, value: str, node: Node) -> None:
        mask = self.mask()
        masked = _bare(value) if mask is None else f"gl.where({mask}, {value}, {py})"
        self.emit(f"{py} = {masked}", node)

    # --- statements -------------------------------------------------------------------------

    def block(self, nodes: list[Node]) -> None:
        self.scopes.append({})
        for n in nodes:
            self.statement(n)
        self.scopes.pop()

    def statement(self, node: Node) -> None:
        kind = node.type
        if kind == "comment":
            return
        method = getattr(self, "_st_" + kind, None)
        if method is None:
            what = {
                "while_statement": "a while loop",
                "do_statement": "a do-while loop",
                "switch_statement": "a switch",
                "goto_statement": "goto",
            }.get(kind, f"the statement `{text_of(node).splitlines()[0]}`")
            advice = _LOOP_ADVICE if "loop" in what else "rewrite it with if/else"
            self.refuse(node, what, advice)
            return
        method(node)

    def _st_compound_statement(self, node: Node) -> None:
        self.block(_named(node))

    def _st_expression_statement(self, node: Node) -> None:
        inner = _named(node)
        if not inner:
            return
        expr = inner[0]
        if expr.type == "assignment_expression":
            self.assignment(expr)
        elif expr.type == "update_expression":
            target = expr.child_by_field_name("argument")
            op = _UPDATE[text_of(expr.child_by_field_name("operator"))]
            current = self.expr(target)
            self.store(target, f"({current.text} {op} 1)", expr)
        elif expr.type == "call_expression":
            self.expr(expr)  # a call for its out parameters
        else:
            self.expr(expr)

    def assignment(self, node: Node) -> None:
        op = text_of(node.child_by_field_name("operator"))
        target = node.child_by_field_name("left")
        value = self.expr(node.child_by_field_name("right"))
        if op == "=":
            self.store(target, value.text, node)
            return
        current = self.expr(target)
        binary = op[:-1]
        if binary == "*" and (current.type.startswith("mat") or value.type.startswith("mat")):
            text = f"gl.mul({current.text}, {value.text})"
        elif binary == "/" and is_int(current.type) and is_int(value.type):
            text = f"gl.idiv({current.text}, {value.text})"
        else:
            text = f"{current.text} {binary} {_paren(value.text)}"
        self.store(target, text, node)

    def store(self, target: Node, value: str, node: Node) -> None:
        """Assign `value` to an lvalue: a name, a swizzle of one, a constant index of one."""
        while target.type == "parenthesized_expression":
            target = _named(target)[0]
        if target.type == "identifier":
            name = text_of(target)
            sym = self.lookup(name)
            if sym is None:
                self.refuse(target, f"the name {name!r} is not declared", "declare it first")
                return
            if name in self.globals and not any(name in s for s in self.scopes):
                self.assigned_globals.add(sym.py)
            self.assign(sym.py, value, node)
            return
        if target.type == "field_expression":
            base = target.child_by_field_name("argument")
            letters = text_of(target.child_by_field_name("field"))
            old = self.expr(base).text
            self.store(base, f'gl.with_swizzle({old}, "{letters}", {value})', node)
            return
        if target.type == "subscript_expression":
            base = target.child_by_field_name("argument")
            index = self.expr(target.child_by_field_name("index") or _named(target)[-1])
            if not index.const:
                self.refuse(target, "an index computed per pixel", "index with a constant")
                return
            old = self.expr(base).text
            self.store(base, f"gl.with_component({old}, {index.text}, {value})", node)
            return
        self.refuse(target, f"assigning to `{text_of(target)}`", "assign to a variable")

    def _st_declaration(self, node: Node) -> None:
        glsl_type = text_of(node.child_by_field_name("type"))
        const = any(c.type == "type_qualifier" and "const" in text_of(c) for c in node.children)
        for decl in node.children_by_field_name("declarator"):
            self.local(decl, glsl_type, const, node)

    def local(self, decl: Node, glsl_type: str, const: bool, node: Node) -> None:
        if decl.type == "init_declarator":
            name_node = decl.child_by_field_name("declarator")
            value = self.expr(decl.child_by_field_name("value"))
            if name_node.type != "identifier":
                self.refuse(decl, "an array", "use separate variables or a vector")
                return
            py = self.declare(text_of(name_node), glsl_type, const and value.const)
            self.emit(f"{py} = {_bare(value.text)}", node)
        elif decl.type == "identifier":
            py = self.declare(text_of(decl), glsl_type)
            self.emit(f"{py} = {zero_of(glsl_type)}", node)
        else:
            self.refuse(decl, "an array", "use separate variables or a vector")

    def _st_if_statement(self, node: Node) -> None:
        cond_node = node.child_by_field_name("condition")
        cond = self.expr(cond_node)
        name = self.fresh("c")
        self.emit(f"{name} = {cond.text}", node)
        self.branch(node.child_by_field_name("consequence"), name)
        alternative = node.child_by_field_name("alternative")
        if alternative is not None:
            body = _named(alternative)
            self.branch(body[0] if body else alternative, f"gl.not_({name})")

    def branch(self, body: Node, factor: str) -> None:
        self.factors.append(factor)
        self.forget_masks()
        self.block([body])
        self.factors.pop()
        self.forget_masks()

    def _st_return_statement(self, node: Node) -> None:
        values = _named(node)
        value = self.expr(values[0]) if values else None
        if self.returns is None:  # the function's last statement: a plain return
            self.final_return = value.text if value else None
            return
        ret, _ = self.returns
        mask = self.mask()
        if value is not None:
            self.assign(ret, value.text, node)
        clear = "live = False" if mask is None else f"live = gl.both(live, gl.not_({mask}))"
        self.emit(clear, node)
        self.dirty.add("live")
        self.forget_masks()

    def _st_break_statement(self, node: Node) -> None:
        self.leave(node, 0)

    def _st_continue_statement(self, node: Node) -> None:
        self.leave(node, 1)

    def leave(self, node: Node, which: int) -> None:
        if not self.loops:
            self.refuse(node, text_of(node) + " outside a loop", "remove it")
            return
        flag = self.loops[-1][which]
        assert flag is not None, "the loop declared its flags when it saw break/continue"
        mask = self.mask()
        clear = f"{flag} = False" if mask is None else f"{flag} = gl.both({flag}, gl.not_({mask}))"
        self.emit(clear, node)
        self.dirty.add(flag)
        self.forget_masks()

    def _st_for_statement(self, node: Node) -> None:
        header = self.loop_header(node)
        if header is None:
            return
        counter, glsl_type, values = header
        body = node.child_by_field_name("body")
        alive = (
            self.fresh("alive")
            if contains(body, ("break_statement",), ("for_statement",))
            else None
        )
        going = (
            self.fresh("going")
            if contains(body, ("continue_statement",), ("for_statement",))
            else None
        )
        if alive:
            self.emit(f"{alive} = True")
        self.scopes.append({})
        py = self.declare(counter, glsl_type, const=True)
        self.emit(f"for {py} in {values}:", node)
        self.indent += 1
        if going:
            self.emit(f"{going} = True")
        self.loops.append((alive, going))
        flags = [f for f in (alive, going) if f]
        self.flags += flags
        if alive:  # from the second iteration on, an earlier one may have left
            self.dirty.add(alive)
        if "live" in self.flags and contains(body, ("return_statement",)):
            self.dirty.add("live")
        self.forget_masks()
        self.block([body])
        del self.flags[len(self.flags) - len(flags) :]
        self.dirty -= set(flags)
        self.forget_masks()
        self.loops.pop()
        if alive:
            self.emit(f"if {alive} is False:  # every pixel has left the loop")
            self.emit("    break")
        self.indent -= 1
        self.scopes.pop()

    def loop_header(self, node: Node) -> tuple[str, str, str] | None:
        """(counter, its type, the Python iterable of its values), or None (refused)."""
        init = node.child_by_field_name("initializer")
        cond = node.child_by_field_name("condition")
        update = node.child_by_field_name("update")
        parts = _loop_parts(init, cond, update)
        if parts is None:
            self.refuse(node, "a for loop of a form the importer cannot unroll", _LOOP_ADVICE)
            return None
        name, glsl_type, start_node, op, bound_node, step = parts
        start, bound = self.expr(start_node), self.expr(bound_node)
        if not (start.const and bound.const):
            which = bound_node if not bound.const else start_node
            self.refuse(
                which,
                f"the loop bound `{text_of(which)}` is not known at import (computed per "
                "pixel, or a parameter)",
                _LOOP_ADVICE,
            )
            return None
        body = node.child_by_field_name("body")
        if _assigns(body, name):
            self.refuse(body, f"the loop counter {name} is changed inside the loop", _LOOP_ADVICE)
            return None
        if glsl_type == "int" and op == "<" and step == "1":
            return name, glsl_type, f"range({start.text}, {bound.text})"
        is_float = "False" if glsl_type in ("int", "uint") else "True"
        values = f'gl.loop_values({start.text}, "{op}", {bound.text}, {step}, {is_float})'
        return name, glsl_type, values


def _bare(text: str) -> str:
    """`text` without the brackets around all of it (an assignment needs none)."""
    if text.startswith("(") and text.endswith(")"):
        depth = 0
        for i, ch in enumerate(text):
            depth += (ch == "(") - (ch == ")")
            if depth == 0 and i < len(text) - 1:
                return text
        return text[1:-1]
    return text


def _paren(text: str) -> str:
    return text if text.replace("_", "").replace(".", "").isalnum() else f"({text})"


def _loop_parts(init, cond, update):
    """(counter, type, start node, comparison, bound node, step text) of a countable loop."""
    if init is None or cond is None or update is None or init.type != "declaration":
        return None
    declarators = init.children_by_field_name("declarator")
    if len(declarators) != 1 or declarators[0].type != "init_declarator":
        return None
    name = text_of(declarators[0].child_by_field_name("declarator"))
    glsl_type = text_of(init.child_by_field_name("type"))
    start = declarators[0].child_by_field_name("value")
    if cond.type != "binary_expression" or text_of(cond.child_by_field_name("left")) != name:
        return None
    op = text_of(cond.child_by_field_name("operator"))
    if op not in ("<", "<=", ">", ">=", "!="):
        return None
    step = _step(update, name)
    if step is None:
        return None
    return name, glsl_type, start, op, cond.child_by_field_name("right"), step


def _step(update: Node, name: str) -> str | None:
    if update.type == "update_expression":
        if text_of(update.child_by_field_name("argument")) != name:
            return None
        return "1" if text_of(update.child_by_field_name("operator")) == "++" else "-1"
    if update.type == "assignment_expression":
        op = text_of(update.child_by_field_name("operator"))
        right = update.child_by_field_name("right")
        if text_of(update.child_by_field_name("left")) != name or right.type != "number_literal":
            return None
        value = text_of(right).rstrip("fFuU")
        if op == "+=":
            return value
        if op == "-=":
            return "-" + value
    return None


def _assigns(body: Node, name: str) -> bool:
    stack = [body]
    while stack:
        n = stack.pop()
        if n.type in ("assignment_expression", "update_expression"):
            target = n.child_by_field_name("left") or n.child_by_field_name("argument")
            if target is not None and text_of(target) == name:
                return True
        stack.extend(n.children)
    return False
