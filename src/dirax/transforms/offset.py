"""Shift the sampling grid by a parameter: AXIS a -> AXIS a + offset[a] (an IR -> IR pass).

The gradient-error metric (§2.9) evaluates programs and their gradients at sub-pixel
positions; adding the offset as a parameter keeps every backend, every gradient transform and
`jax.vmap` over batches of offsets working unchanged, and neighbour reads stay one grid step
away from the shifted sample.
"""

from __future__ import annotations

from dirax.ir.graph import Graph, ParamSpec, copy_into
from dirax.ir.node import GraphBuilder, Node
from dirax.ir.ops import Op
from dirax.ir.regions import copy_loops
from dirax.ir.verify import verify

OFFSET_PARAM = "__offset"


def with_axis_offsets(graph: Graph) -> Graph:
    """`graph` with a new vector parameter `__offset` (one component per axis) added to every
    axis coordinate."""
    m = len(graph.axes)
    spec = ParamSpec(OFFSET_PARAM, m, (0.0,) * m, (-1.0,) * m, (1.0,) * m, True)
    b = GraphBuilder()

    def shifted(node: Node) -> Node | None:
        if node.op is not Op.AXIS:
            return None
        shift = b.leaf(Op.PARAM, (OFFSET_PARAM, node.arg))
        return b.node(Op.ADD, b.leaf(Op.AXIS, node.arg), shift)

    new = copy_into(b, graph, shifted)
    record = copy_loops(b, graph, new, shifted)  # ray-marching loop records follow the copy
    return verify(
        Graph(
            f"{graph.name}.offset",
            tuple(new[o.id] for o in graph.outputs),
            graph.axes,
            (*graph.params, spec),
            graph.output_names,
            inputs=graph.inputs,
            record=record,
        )
    )
