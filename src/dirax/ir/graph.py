"""A graph: output nodes plus what a backend needs to evaluate them (axes, parameters, inputs),
and the typed record of what the pass that built it knows about them (`GraphRecord`).

Graphs and their records are immutable. Passes read graphs through `topo_order()` (iterative
and DAG-aware: a shared node appears once) and build a new graph with a fresh `GraphBuilder`,
giving it its record when it is built: a pass chooses, field by field, what of its input's
record is still true of its output (a record that names nodes must be rebuilt with them, e.g.
`ir.regions.copy_loops`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, NamedTuple

from dirax.ir.node import GraphBuilder, Node
from dirax.ir.ops import Op

if TYPE_CHECKING:  # the record types that name nodes live beside the passes that read them
    from dirax.ir.flip_free import FlipFree
    from dirax.ir.regions import MarchLoop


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


class ParamComponent(NamedTuple):
    """One float component of a declared parameter: `param`[`index`] (equal to the plain tuple
    (param, index) the gradient sweeps key their adjoints by)."""

    param: str
    # shadows tuple.index on purpose: the field reads as what it is, the component's index, and
    # nothing searches a two-element ParamComponent with tuple.index
    index: int  # type: ignore[assignment]


@dataclass(frozen=True)
class Traced:
    """What tracing a program recorded besides its nodes (set by `dsl.program`)."""

    channels: int  # 0: one scalar output; else the number of channels of its vector output
    components: tuple[str, ...]  # removable components (dx.eliminate_if_unused), trace order


@dataclass(frozen=True)
class Sums:
    """Outputs a backend adds up over the grid instead of returning per sample: a gradient's
    adjoint densities, whose sum is the vector-Jacobian product (`transforms.reverse`)."""

    outputs: tuple[int, ...]  # indices into graph.outputs
    pad: tuple[int, ...]  # per axis: samples the summed region extends past each grid edge


@dataclass(frozen=True)
class Gradient:
    """What a gradient transform's outputs are, as data (the output names are only labels)."""

    wrt: tuple[ParamComponent | None, ...]  # per output: its parameter component, or None
    dirac: tuple[ParamComponent, ...] = ()  # Aδ: the components some discontinuity moves

    def outputs_of(self, param: str) -> list[int]:
        """Indices of the outputs that are adjoints of a component of `param`."""
        return [i for i, c in enumerate(self.wrt) if c is not None and c.param == param]


@dataclass(frozen=True)
class GraphRecord:
    """Everything a graph says about itself beyond its nodes; each field is None / empty when
    it does not apply. Built with the graph and never changed (a pass builds a new one)."""

    traced: Traced | None = None  # a traced program and the passes that keep its outputs
    loops: tuple[MarchLoop, ...] = ()  # ray-marching loops (ir.regions), nodes of this graph
    sums: Sums | None = None  # outputs summed over the grid
    gradient: Gradient | None = None  # a gradient transform's outputs
    flip_free: FlipFree | None = None  # an Aδ graph's cheap twin (ir.flip_free)
    smoothed: bool = False  # built by the smoothing transform


@dataclass(frozen=True, eq=False)
class Graph:
    """Output fields of a program over the sampling axes.

    `outputs[i]` is named `output_names[i]`; a transform's extra leaves are named in `inputs`
    (INPUT nodes such as cotangents) and all parameters in `params`; `record` holds the rest.
    """

    name: str
    outputs: tuple[Node, ...]
    axes: tuple[str, ...]
    params: tuple[ParamSpec, ...]
    output_names: tuple[str, ...] = ()
    inputs: tuple[str, ...] = ()
    record: GraphRecord = GraphRecord()

    def __post_init__(self):
        if not self.output_names:
            object.__setattr__(
                self, "output_names", tuple(f"out{i}" for i in range(len(self.outputs)))
            )
        gradient = self.record.gradient
        if gradient is not None and len(gradient.wrt) != len(self.outputs):
            raise ValueError(f"graph {self.name!r}: Gradient.wrt must name every output")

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


def sums_of(graph: Graph) -> Sums:
    """The graph's summed outputs and their padding (none, unpadded, for most graphs)."""
    return graph.record.sums or Sums((), (0,) * len(graph.axes))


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
