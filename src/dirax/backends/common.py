"""What every backend shares: the check that it can lower a graph, the one evaluation loop over
the linearized graph, and the result every `evaluate` returns.

Every backend evaluates a graph the same way: one pass over `graph.nodes` (sources before
users), each leaf read by the backend's leaf reader (`LeafReader`: where the samples are, how a
parameter, an input field or a random draw is read there), each other op looked up in the
backend's op table (the NumPy semantics, or the JAX lowering of the same definitions). Only the
leaves and NEIGHBOR depend on the grid, so the loop (`run_graph`) is written once, and a
backend differs from the reference only in its reader and its table.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Mapping
from typing import Any, Protocol

import numpy as np

from dirax.errors import UnsupportedOpError, warn_user
from dirax.ir.graph import Graph, sums_of
from dirax.ir.node import Node
from dirax.ir.ops import DType, Op

LOWER_ADVICE = "Use another backend (e.g. backend='numpy') or rewrite those operations."


def check_supported(
    graph: Graph,
    supported: frozenset[Op],
    backend: str,
    *,
    subject: str | None = None,
    verb: str = "lower",
    reason: Callable[[Op], str] | None = None,
    advice: str = LOWER_ADVICE,
) -> None:
    """Raise one UnsupportedOpError naming every op of `graph` the backend lacks (with counts).

    The message reads "{subject} cannot {verb} N op(s) used by 'name':" (subject defaults to
    "the {backend} backend"), then one line per op, with `reason(op)` after it when given, then
    `advice`.
    """
    missing = Counter(n.op for n in graph.nodes if n.op not in supported)
    if not missing:
        return
    lines = []
    for op, count in sorted(missing.items(), key=lambda kv: kv[0].name):
        first = next(n for n in graph.nodes if n.op is op)
        where = f", first at {first.loc}" if first.loc else ""
        why = f": {reason(op)}" if reason is not None else ""
        lines.append(f"  {op.name.lower()} ({count} node{'s' * (count > 1)}{where}){why}")
    subject = subject if subject is not None else f"the {backend} backend"
    raise UnsupportedOpError(
        f"{subject} cannot {verb} {len(missing)} op(s) used by {graph.name!r}:\n"
        + "\n".join(lines)
        + "\n"
        + advice
    )


class LeafReader(Protocol):
    """How one backend reads the grid-dependent parts of a graph over the samples it evaluates.

    Values are whatever the backend's op table computes on (NumPy or JAX arrays, broadcastable
    to the evaluated samples)."""

    def const(self, value: float | bool, dtype: DType) -> Any:
        """A constant of the node's dtype."""

    def axis(self, axis: int) -> Any:
        """The coordinate along `axis`: sample index i sits at i + 0.5."""

    def param(self, name: str, index: int) -> Any:
        """Component `index` of parameter `name`."""

    def input(self, name: str) -> Any:
        """The INPUT field `name` at the samples."""

    def random(self, stream: int) -> Any:
        """The uniform draw of RANDOM stream `stream` at the samples (`semantics.hash_uniform`)."""

    def neighbor(self, node: Node, values: Mapping[int, Any]) -> Any:
        """NEIGHBOR(x, axis, offset): x at index i + offset along axis (`values` holds x)."""


def read_leaf(reader: LeafReader, node: Node) -> Any:
    """The value of leaf `node` through `reader`: the one dispatch over the leaf ops."""
    op = node.op
    if op is Op.CONST:
        return reader.const(node.arg, node.dtype)
    if op is Op.AXIS:
        return reader.axis(node.arg)
    if op is Op.PARAM:
        name, index = node.arg
        return reader.param(name, index)
    if op is Op.INPUT:
        return reader.input(node.arg)
    if op is Op.RANDOM:
        return reader.random(node.arg)
    raise AssertionError(op)


def run_graph(
    graph: Graph,
    reader: LeafReader,
    table: Mapping[Op, Callable[..., Any]],
    finish: Callable[[Node, Any], Any] | None = None,
    free_dead: bool = False,
) -> dict[int, Any]:
    """Every node's value by node id, sources before users: leaves and NEIGHBOR through
    `reader`, other ops through `table[op]`; `finish(node, value)` post-processes each value
    (a dtype cast, a fusion barrier). With free_dead, a value is dropped after its last use
    (outputs are kept), so memory follows the live values rather than the graph."""
    last_use: dict[int, int] = {}
    if free_dead:
        for i, node in enumerate(graph.nodes):
            for s in node.src:
                last_use[s.id] = i
    keep = {o.id for o in graph.outputs}
    values: dict[int, Any] = {}
    for i, node in enumerate(graph.nodes):
        if not node.src:
            value = read_leaf(reader, node)
        elif node.op is Op.NEIGHBOR:
            value = reader.neighbor(node, values)
        else:
            value = table[node.op](*[values[s.id] for s in node.src])
        values[node.id] = value if finish is None else finish(node, value)
        if free_dead:
            for sid in {s.id for s in node.src}:
                if last_use[sid] == i and sid not in keep:
                    del values[sid]
    return values


class Evaluation:
    """Fields (outputs not summed, over the grid) and sums (outputs summed over the grid)."""

    def __init__(self, fields: list[np.ndarray], sums: list[np.ndarray]):
        self.fields = fields
        self.sums = sums


def output_roles(graph: Graph) -> tuple[list[int], list[int], tuple[int, ...]]:
    """Indices of field outputs, of summed outputs, and the padding of the summed region."""
    sums = sums_of(graph)
    summed = list(sums.outputs)
    fields = [i for i in range(len(graph.outputs)) if i not in summed]
    pad = sums.pad
    return fields, summed, pad


class NonFiniteWarning(UserWarning):
    """A program produced NaN or Inf somewhere; run with check=True to find the node."""


def warn_if_nonfinite(graph: Graph, fields, sums) -> None:
    bad = sum(int(np.size(f) - np.isfinite(f).sum()) for f in [*fields, *sums])
    if bad:
        warn_user(
            f"program {graph.name!r} produced NaN/Inf at {bad} samples; "
            "run with check=True (CLI: --check) to find the node that produced them",
            NonFiniteWarning,
        )
