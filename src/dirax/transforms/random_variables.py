"""Random variables on parameters: PARAM -> PARAM + s * range * (RANDOM - 1/2) (IR -> IR).

The pass behind `dx.with_random_variables` (dissertation §3.3; `dirax.random_variables`
chooses the components and their ranges). Each listed parameter component theta_i is
replaced, at every sample, by

    theta_i(sample) = theta_i + s_i * range_i * (U_i(sample) - 1/2),   U_i ~ U[0, 1),

with U_i the RANDOM leaf of its own stream and s_i component i of a new parameter
`<name>__scale` (same shape as the parameter). The graph's other nodes are copied unchanged,
so with every s_i = 0 the output is the source's. The result is node for node the graph that
tracing a wrapper function with the same jitter gives (see `substitute.py`).
"""

from __future__ import annotations

from dataclasses import dataclass

from dirax.ir.graph import Graph, ParamSpec
from dirax.ir.node import GraphBuilder, Node
from dirax.ir.ops import Op
from dirax.transforms.substitute import substituted, trace_start

SCALE_SUFFIX = "__scale"


@dataclass(frozen=True)
class Jittered:
    """One perturbed component: parameter `name`, component `index`, its range (`span`) and
    the random stream of its U."""

    name: str
    index: int
    span: float
    stream: int


def _jitter(builder: GraphBuilder, c: Jittered) -> Node:
    """theta + (s * range) * (U - 1/2), built in the order a trace of that expression is."""
    u = builder.node(Op.SUB, builder.leaf(Op.RANDOM, c.stream), builder.const(0.5))
    scale = builder.leaf(Op.PARAM, (c.name + SCALE_SUFFIX, c.index))
    amplitude = builder.node(Op.MUL, scale, builder.const(c.span))
    theta = builder.leaf(Op.PARAM, (c.name, c.index))
    return builder.node(Op.ADD, theta, builder.node(Op.MUL, amplitude, u))


def with_jitter(
    graph: Graph, components: tuple[Jittered, ...], scales: tuple[ParamSpec, ...], name: str
) -> Graph:
    """`graph` with `components` perturbed; `scales` are the added `<name>__scale` parameters
    (appended to the graph's), `name` the new graph's name."""
    params = (*graph.params, *scales)
    builder = trace_start(graph, params)
    jittered = {(c.name, c.index): _jitter(builder, c) for c in components}

    def leaf(node: Node) -> Node | None:
        return jittered.get(node.arg) if node.op is Op.PARAM else None

    return substituted(builder, graph, leaf, name, params)


@dataclass(frozen=True)
class RandomVariables:
    """The pass as a step of a derived program: `apply(graph)`, adding the scale `params`;
    `noisy` lists the perturbed components by parameter."""

    components: tuple[Jittered, ...]
    params: tuple[ParamSpec, ...]

    @property
    def noisy(self) -> dict[str, tuple[int, ...]]:
        out: dict[str, tuple[int, ...]] = {}
        for c in self.components:
            out[c.name] = (*out.get(c.name, ()), c.index)
        return out

    def apply(self, graph: Graph) -> Graph:
        return with_jitter(graph, self.components, self.params, graph.name)
