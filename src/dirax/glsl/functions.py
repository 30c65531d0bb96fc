# tree-sitter types every field child as optional; the grammar guarantees the fields read here
# mypy: disable-error-code="union-attr, arg-type"
"""One GLSL user function -> one Python `def` (part of `dirax.glsl.translate`).

A function whose only `return` is its last statement returns that value; one with early
returns keeps `result` and `live` (see `statements.py`). `out`/`inout` parameters come back as
extra return values, `(result, out1, ...)`, or the outs alone for a void function; a call
assigns them to the caller's arguments through the caller's mask.
"""

from __future__ import annotations

from tree_sitter import Node

from dirax.glsl.expressions import Value
from dirax.glsl.statements import FunctionInfo, StatementWriter, zero_of


def walk(root: Node):
    """Every node under `root`, iteratively (pre-order)."""
    stack = [root]
    while stack:
        node = stack.pop()
        yield node
        stack.extend(reversed(node.children))


def _named(node: Node) -> list[Node]:
    return [c for c in node.named_children if c.type != "comment"]


class FunctionWriter(StatementWriter):
    """One user function as a Python `def` (returns and out parameters handled)."""

    filename = "<glsl>"

    def body(self, info: FunctionInfo) -> list[str]:
        self.scopes = [{}]
        self.taken |= {"result", "live"}
        params = [self.declare(p.name, p.type) for p in info.params]
        body_node = info.node.child_by_field_name("body")
        statements = _named(body_node)
        returns = [n for n in walk(body_node) if n.type == "return_statement"]
        last = statements[-1] if statements and statements[-1].type == "return_statement" else None
        early = any(r is not last for r in returns)
        if early:
            self.returns = ("result", info.type)
            self.flags.append("live")
            if info.type != "void":
                self.emit(f"result = {zero_of(info.type)}")
            self.emit("live = True")
        for statement in statements if early or last is None else statements[:-1]:
            self.statement(statement)  # in the scope of the parameters
        if not early and last is not None:
            self._st_return_statement(last)
        outs = [self.scopes[0][info.params[i].name].py for i in info.outs]
        value = "result" if early else self.final_return
        returned = ([value] if info.type != "void" else []) + outs
        if returned:
            self.emit(f"return {', '.join(r for r in returned if r is not None)}")
        row = info.node.start_point[0]
        signature = f"def {info.py}({', '.join(params)}):  # {row + 1}: {self.lines_of(row)}"
        declared = sorted(self.assigned_globals)
        lines = [signature] + ([f"    global {', '.join(declared)}"] if declared else [])
        return lines + (self.lines or ["    pass"])

    def lines_of(self, row: int) -> str:
        return self.source_lines[row].strip()

    def call_user(self, node: Node, name: str, args: list[Node]) -> Value:
        info = self.functions[name]
        if len(args) != len(info.params):
            self.refuse(
                node, f"{name} takes {len(info.params)} arguments, got {len(args)}", "fix the call"
            )
            return Value("0.0", "float", True)
        values = [self.expr(a) for a in args]
        call = f"{info.py}({', '.join(v.text for v in values)})"
        if not info.outs:
            return Value(call, info.type, False)
        tmp = self.fresh("r")
        self.emit(f"{tmp} = {call}", node)
        first = 0 if info.type == "void" else 1
        single = info.type == "void" and len(info.outs) == 1
        for k, i in enumerate(info.outs):
            self.store(args[i], tmp if single else f"{tmp}[{first + k}]", node)
        return Value(f"{tmp}[0]" if info.type != "void" else "None", info.type, False)
