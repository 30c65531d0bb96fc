"""A graph: output nodes plus what a backend needs to evaluate them (axes, parameters, inputs).

Graphs are immutable. Passes read them through `topo_order()` (iterative and DAG-aware: a shared
node appears once) and build a new graph with a fresh `GraphBuilder`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

from dirax.ir.node import GraphBuilder, Node
from dirax.ir.ops import Op


@dataclass(frozen=True)
class ParamSpec:
    """A declared parameter: `size` float components with a default and a range."""

    name: str
    size: int
    default: tuple[float, ...]
    lo: tuple[float, ...]
    hi: tuple[float, ...]
    is_vector: bool = False  # declared as a tuple (shape (size,)) rather than a scalar

    @property
    def shape(self) -> tuple[int, ...]:
        return (self.size,) if self.is_vector else ()


@dataclass(frozen=True, eq=False)
class Graph:
    """Output fields of a program over the sampling axes.

    `outputs[i]` is named `output_names[i]`; a transform's extra leaves are named in `inputs`
    (INPUT nodes such as cotangents) and all parameters in `params`.
    """

    name: str
    outputs: tuple[Node, ...]
    axes: tuple[str, ...]
    params: tuple[ParamSpec, ...]
    output_names: tuple[str, ...] = ()
    inputs: tuple[str, ...] = ()
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        if not self.output_names:
            object.__setattr__(
                self, "output_names", tuple(f"out{i}" for i in range(len(self.outputs)))
            )

    @cached_property
    def nodes(self) -> tuple[Node, ...]:
        """Every node reachable from the outputs, sources before users."""
        return topo_order(self.outputs)

    def param(self, name: str) -> ParamSpec:
        for spec in self.params:
            if spec.name == name:
                return spec
        raise KeyError(name)

    def count(self, op: Op) -> int:
        return sum(1 for n in self.nodes if n.op is op)


def topo_order(roots: tuple[Node, ...] | list[Node]) -> tuple[Node, ...]:
    """Post-order over the DAG below `roots`, without recursion; each node once, deterministic."""
    seen: set[int] = set()
    order: list[Node] = []
    stack: list[tuple[Node, bool]] = [(r, False) for r in reversed(roots)]
    while stack:
        node, expanded = stack.pop()
        if expanded:
            order.append(node)
            continue
        if node.id in seen:
            continue
        seen.add(node.id)
        stack.append((node, True))
        for s in reversed(node.src):
            if s.id not in seen:
                stack.append((s, False))
    return tuple(order)


def copy_into(
    builder: GraphBuilder, graph: Graph, leaf: Callable[[Node], Node | None] | None = None
) -> dict[int, Node]:
    """Rebuild every node of `graph` in `builder`; returns old node id -> new node.

    `leaf`, if given, may return a replacement for a leaf (or None to keep it as it is).
    """
    new: dict[int, Node] = {}
    for node in graph.nodes:
        new[node.id] = copy_node(builder, node, new, leaf)
    return new


def copy_node(
    builder: GraphBuilder,
    node: Node,
    new: dict[int, Node],
    leaf: Callable[[Node], Node | None] | None = None,
) -> Node:
    """`node` rebuilt in `builder`, its sources read from `new` (old id -> new node, already
    holding them); `leaf` as for `copy_into`."""
    replacement = leaf(node) if leaf is not None and not node.src else None
    if replacement is not None:
        return replacement
    if node.op is Op.CONST:
        return builder.const(node.arg)
    if not node.src:
        return builder.leaf(node.op, node.arg, node.loc)
    src = [new[s.id] for s in node.src]
    return builder.node(node.op, *src, arg=node.arg, loc=node.loc)
