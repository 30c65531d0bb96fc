"""A readable text dump of a graph: one SSA line per shared node, with the user's source line.

Used by `dirax info --dump`, by the pipeline's per-pass dumps and in error messages.
"""

from __future__ import annotations

from dirax.ir.graph import Graph
from dirax.ir.node import Node
from dirax.ir.ops import Op


def _operand(node: Node) -> str:
    if node.op is Op.CONST:
        return repr(node.arg)
    return f"%{node.id}"


def format_node(node: Node, graph: Graph) -> str:
    op = node.op
    if op is Op.CONST:
        rhs = f"const {node.arg!r}"
    elif op is Op.AXIS:
        rhs = f"axis {graph.axes[node.arg]}"
    elif op is Op.PARAM:
        name, index = node.arg
        rhs = f"param {name}" + (f"[{index}]" if graph.param(name).is_vector else "")
    elif op is Op.RANDOM:
        rhs = f"random stream={node.arg}"
    elif op is Op.INPUT:
        rhs = f"input {node.arg}"
    elif op is Op.NEIGHBOR:
        axis, offset = node.arg
        rhs = f"neighbor {_operand(node.src[0])} {graph.axes[axis]}{offset:+d}"
    else:
        rhs = f"{op.name.lower()} " + ", ".join(_operand(s) for s in node.src)
    line = f"  %{node.id}: {node.dtype.value} = {rhs}"
    if node.loc is not None:
        line = f"{line:<56}  # {node.loc.file.rsplit('/', 1)[-1]}:{node.loc.line}"
    return line


def dump(graph: Graph) -> str:
    """The whole graph as text; constants are printed inline, not as lines."""
    params = ", ".join(f"{p.name}[{p.size}]" if p.is_vector else p.name for p in graph.params)
    head = f"graph {graph.name}(axes: {', '.join(graph.axes)}; params: {params})"
    if graph.inputs:
        head += f" inputs: {', '.join(graph.inputs)}"
    body = [format_node(n, graph) for n in graph.nodes if n.op is not Op.CONST]
    outs = [
        f"  out {name} = {_operand(o)}"
        for name, o in zip(graph.output_names, graph.outputs, strict=True)
    ]
    return "\n".join([head, *body, *outs])
