"""Copy a graph with some of its leaves replaced: the shared step of the derivation passes.

A `dirax.Program` derived by resampling (`resample.py`) or by random variables
(`random_variables.py`) is its source graph with AXIS or PARAM leaves replaced by small
expressions. Such a pass starts its builder the way a trace starts (every axis, then every
parameter component, in declaration order), builds the replacements, then copies the source
nodes in the order they were created (node ids), not in a traversal order. That is the node
order a re-trace of the wrapped Python function gave (the old way to derive a program), so
commutative operands sort the same way and the derived graph is that re-trace, node for node.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

from dirax.ir.graph import Graph, ParamSpec, copy_node, topo_order
from dirax.ir.node import GraphBuilder, Node
from dirax.ir.ops import Op
from dirax.ir.regions import MarchLoop, copy_loops, march_loops
from dirax.ir.verify import verify


def trace_start(graph: Graph, params: tuple[ParamSpec, ...]) -> GraphBuilder:
    """A builder holding the leaves a trace creates first: each axis, then each component of
    `params` (the derived graph's parameters) in order."""
    builder = GraphBuilder()
    for axis in range(len(graph.axes)):
        builder.leaf(Op.AXIS, axis)
    for spec in params:
        for i in range(spec.size):
            builder.leaf(Op.PARAM, (spec.name, i))
    return builder


def substituted(
    builder: GraphBuilder,
    graph: Graph,
    leaf: Callable[[Node], Node | None],
    name: str,
    params: tuple[ParamSpec, ...],
    record: Callable[[MarchLoop], MarchLoop] | None = None,
) -> Graph:
    """`graph` rebuilt in `builder` in creation order, each leaf for which `leaf` returns a
    node replaced by it, its loop records carried along (`copy_loops`; then `record` maps each
    copied record, for fields that are derivatives by a replaced leaf); verified."""
    loop_nodes = [n for loop in march_loops(graph) for n in loop.nodes()]
    new: dict[int, Node] = {}
    for node in sorted(topo_order((*graph.outputs, *loop_nodes)), key=lambda n: n.id):
        new[node.id] = copy_node(builder, node, new, leaf)
    carried = copy_loops(builder, graph, new, leaf)  # every record node is in `new` already
    if record is not None and carried.loops:
        carried = replace(carried, loops=tuple(record(loop) for loop in carried.loops))
    outputs = tuple(new[o.id] for o in graph.outputs)
    derived = Graph(
        name, outputs, graph.axes, params, graph.output_names, inputs=graph.inputs, record=carried
    )
    return verify(derived)
