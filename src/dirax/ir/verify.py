"""The IR verifier: checks that a graph is well formed. Runs after every pass in tests.

A failure here is a bug in a dirax pass (or in hand-built IR), never a user error, so the
message lists every problem with node ids to look up in the text dump (ir.printer).
"""

from __future__ import annotations

import weakref

from dirax.errors import IRVerificationError
from dirax.ir.graph import Graph
from dirax.ir.node import Node
from dirax.ir.ops import ARITY, DType, Op, operand_dtypes, result_dtype


def _arg_problem(node: Node, graph: Graph, params: dict[str, int]) -> str | None:
    op, arg = node.op, node.arg
    if op is Op.CONST:
        want = bool if node.dtype is DType.BOOL else float
        return None if isinstance(arg, want) else f"CONST arg {arg!r} is not a {want.__name__}"
    if op is Op.AXIS:
        ok = isinstance(arg, int) and 0 <= arg < len(graph.axes)
        return None if ok else f"AXIS index {arg!r} outside axes {graph.axes}"
    if op is Op.PARAM:
        if not (isinstance(arg, tuple) and len(arg) == 2 and arg[0] in params):
            return f"PARAM {arg!r} names no declared parameter"
        return None if 0 <= arg[1] < params[arg[0]] else f"PARAM {arg!r} index out of range"
    if op is Op.RANDOM:
        return None if isinstance(arg, int) and arg >= 0 else f"RANDOM stream {arg!r} is not >= 0"
    if op is Op.INPUT:
        return None if arg in graph.inputs else f"INPUT {arg!r} is not listed in graph.inputs"
    if op is Op.NEIGHBOR:
        ok = (
            isinstance(arg, tuple)
            and len(arg) == 2
            and 0 <= arg[0] < len(graph.axes)
            and isinstance(arg[1], int)
            and arg[1] != 0
        )
        return None if ok else f"NEIGHBOR arg {arg!r} is not (axis index, nonzero offset)"
    return None if arg is None else f"{op.name} takes no arg, got {arg!r}"


# graphs are immutable, so one that passed stays valid: the transforms verify what they build
# and the compile pipeline verifies after each pass, and the second check of a graph is free
_VERIFIED: weakref.WeakSet[Graph] = weakref.WeakSet()


def verify(graph: Graph) -> Graph:
    """Raise IRVerificationError listing every problem; return the graph unchanged if none."""
    if graph in _VERIFIED:
        return graph
    problems: list[str] = []
    params = {p.name: p.size for p in graph.params}
    position: dict[int, int] = {}
    if len(graph.output_names) != len(graph.outputs):
        problems.append("output_names and outputs differ in length")
    for i, node in enumerate(graph.nodes):
        if node.id in position:
            problems.append(f"{node!r}: node id used twice")
        position[node.id] = i
        if len(node.src) != ARITY[node.op]:
            problems.append(
                f"{node!r}: {len(node.src)} sources, {node.op.name} needs {ARITY[node.op]}"
            )
            continue
        if node.src:
            dtypes = tuple(s.dtype for s in node.src)
            if dtypes != operand_dtypes(node.op, dtypes):
                problems.append(f"{node!r}: operand dtypes {[d.value for d in dtypes]}")
            elif node.dtype is not result_dtype(node.op, dtypes):
                problems.append(f"{node!r}: dtype {node.dtype.value} is wrong for its op")
        for s in node.src:
            if position.get(s.id, i) >= i:
                problems.append(f"{node!r}: source {s!r} does not come before it")
        problem = _arg_problem(node, graph, params)
        if problem:
            problems.append(f"{node!r}: {problem}")
    for name, out in zip(graph.output_names, graph.outputs, strict=False):
        if out.dtype is not DType.FLOAT:
            problems.append(f"output {name} is {out.dtype.value}, outputs must be float")
    if problems:
        listing = "\n  ".join(problems[:50])
        more = f"\n  ... and {len(problems) - 50} more" if len(problems) > 50 else ""
        raise IRVerificationError(
            f"graph {graph.name!r} is malformed ({len(problems)} problems):\n  {listing}{more}"
        )
    _VERIFIED.add(graph)
    return graph
