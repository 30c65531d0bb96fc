"""The program-trace transform (spec ch. 6 §2): a graph whose outputs are its kept intermediates.

An IR -> IR pass, registered in `dirax.compile` as the transform "trace_features" (the pass
named "trace" is the first one, tracing Python to IR; this one runs after it). Its output
graph returns, per sample, one float per *channel*: the program's own outputs first (the RGB,
always kept), then every intermediate scalar that survives the reductions of §6.3.2, in the
post-order depth-first order of `Graph.nodes` (sources before users, deterministic):

    constants       CONST nodes are dropped (a parameter is kept: it varies between images)
    built-ins       the internals of a DSL built-in call are dropped (see below)
    duplicates      structurally equal nodes are one node already (the builder hash-conses
                    them when the program is traced), so each value appears once
    affine          y = x + c, x - c, c - x, c·x, x / c, -x, x + x, and the 0/1 float view
                    select(b, c1, c0) of a bool b carry nothing x does not: y is dropped, x kept
    loops           an iterative-improvement loop (§6.3.2 Defs 16-19) logs its last
                    iteration only. `dx.raymarch` loops are one by construction (t_n = t_{n-1}
                    + sdf(...), Def 16; the hit, normal and label are functions of the final
                    t, Def 17): every node only read through the loop's t / hit / invalid
                    (its unrolled iterations) is dropped; t, hit and the SDF re-traced at
                    the final position stay. A Python loop, unrolled when traced, is found
                    by its carried variables (`python_loop_iterations`: runs of updates made
                    on one source line, each reading the one before, feeding back) and
                    classified by Defs 16-19; the Mandelbrot escape loop is not one (its z
                    update reads z itself), so all its iterations are kept
    subsample       every n-th remaining intermediate, n = argmin |outputs + ceil(M / n) -
                    target| (ties: the smaller n; target 200), order preserved

Both branches of every select are ordinary nodes of the graph, so both are in the trace.
Loops are unrolled to their bound when traced; an iteration after termination carries the
previous value through the program's own select(done, old, new), i.e. the final-iteration fill
of §6.5.6 (`fill="final"`, the default). `fill="zero"` is the emulation mode of §6.3.1: a
channel computed only for one branch of a select (its exclusive cone) is 0 where that branch
is not taken, AND-ed over nested selects; the program outputs are unchanged.

Built-in internals (§6.3.2 b): the DSL's multi-node built-ins (smoothstep, normalize, dot,
mix, ...) mark the nodes they make with their call (`SourceLoc.builtin`, `dsl.trace.builtin`);
a node read only inside its own call is dropped, the values the call returns stay. A bool
channel is returned as 0.0 / 1.0.

`trace_layout(graph, options)` says what is kept (the channels, with node id, op and the
user's source line, and the count after each reduction: `dirax trace info`);
`trace_features(graph, options)` builds the graph. `docs/traces.md` describes both.
"""

from __future__ import annotations

import hashlib
import math
import os
from dataclasses import dataclass

from dirax.errors import DiraxError
from dirax.ir.graph import Graph, GraphRecord, copy_into
from dirax.ir.node import GraphBuilder, Node, SourceLoc
from dirax.ir.ops import DType, Op
from dirax.ir.verify import verify
from dirax.transforms.trace_loops import loop_iterations, python_loop_iterations, reached

DEFAULT_TARGET = 200  # §6.3.2 (d): the subsampled trace length closest to 200
FILLS = ("final", "zero")
AFFINE_OPS = frozenset({Op.ADD, Op.SUB, Op.MUL, Op.DIV})


class TraceFeaturesError(DiraxError):
    """A program cannot be traced into features: no intermediate values, bad options, or a
    trace too large to render at the requested size."""


class TraceLayoutError(TraceFeaturesError):
    """Data fitted to one trace layout (a whitening file, a checkpoint) used with another."""


@dataclass(frozen=True)
class TraceOptions:
    """What the trace keeps: `target` channels after subsampling (None: no subsampling, the
    whole reduced trace, e.g. boids), `fill` "final" (unused iterations / untaken branches
    carry the program's own values) or "zero" (the §6.3.1 emulation mode)."""

    target: int | None = DEFAULT_TARGET
    fill: str = "final"

    def __post_init__(self):
        if self.fill not in FILLS:
            raise TraceFeaturesError(f"fill must be one of {', '.join(FILLS)}, got {self.fill!r}")
        if self.target is not None and (
            isinstance(self.target, bool) or not isinstance(self.target, int) or self.target < 1
        ):
            raise TraceFeaturesError(
                f"target must be a positive channel count or None, got {self.target!r}"
            )


@dataclass(frozen=True)
class Channel:
    """One feature of the trace: the value of node `node_id` (op `op`, created at `loc` in the
    user's code) at each sample; `role` is "output" (the program's own output) or
    "intermediate"."""

    index: int
    node_id: int
    op: str
    dtype: str
    role: str
    loc: SourceLoc | None
    leaf: str = ""  # for a leaf: "axis x", "param zoom[0]", "random 3"

    @property
    def where(self) -> str:
        """The user's source line, `file.py:12: code`, a leaf's name, or "?"."""
        if self.loc is None:
            return self.leaf or "?"
        text = f"{os.path.basename(self.loc.file)}:{self.loc.line}"
        return f"{text}: {self.loc.code}" if self.loc.code else text

    @property
    def name(self) -> str:
        """The output name of the channel in the trace graph: `c3 %17 mul @ shader.py:12`."""
        line = self.leaf or "?"
        if self.loc is not None:
            line = f"{os.path.basename(self.loc.file)}:{self.loc.line}"
        return f"c{self.index} %{self.node_id} {self.op} @ {line}"

    def describe(self) -> str:
        return f"c{self.index:<4} %{self.node_id:<6} {self.op:<8} {self.role:<12} {self.where}"


@dataclass(frozen=True)
class TraceLayout:
    """What `trace_features` keeps of a graph: `channels` (outputs first), the channel count
    after each reduction (`stages`: (label, count) in order), the subsampling `stride` n."""

    graph_name: str
    options: TraceOptions
    channels: tuple[Channel, ...]
    stages: tuple[tuple[str, int], ...]
    stride: int
    outputs: int  # how many channels are the program's outputs (the first ones)

    def __len__(self) -> int:
        return len(self.channels)

    @property
    def fingerprint(self) -> str:
        """A short hash of the layout (program, each channel's node, op and source line,
        options): data fitted to one layout (whitening, a checkpoint) checks it."""
        h = hashlib.sha256(self.graph_name.encode())
        h.update(repr((self.options.target, self.options.fill)).encode())
        for c in self.channels:
            line = None if c.loc is None else (os.path.basename(c.loc.file), c.loc.line)
            h.update(repr((c.node_id, c.op, c.role, line)).encode())
        return h.hexdigest()[:16]


def _affine_source(node: Node) -> Node | None:
    """x when `node` is x + c, x - c, c - x, c·x, x / c, -x, x + x or select(x, c1, c0) with
    x not constant (a constant offset or scaling of its neighbour x), else None."""
    src = node.src
    if node.op is Op.NEG:
        return src[0]
    if node.op in AFFINE_OPS:
        a, b = src
        if node.op is Op.ADD and a is b:
            return a
        if b.op is Op.CONST and a.op is not Op.CONST:
            return a if not (node.op is Op.DIV and b.arg == 0.0) else None
        if a.op is Op.CONST and b.op is not Op.CONST and node.op is not Op.DIV:
            return b
    if node.op is Op.SELECT and src[1].op is Op.CONST and src[2].op is Op.CONST:
        return src[0]
    return None


def _without_affine(nodes: list[Node], outputs: set[int]) -> list[Node]:
    """`nodes` (sources first) without those that are a constant offset or scaling of a value
    the trace already holds (a kept channel, an output, or such a node itself); an affine view
    of a dropped value (a built-in's internal) stays, as its stand-in."""
    available = set(outputs)
    kept = []
    for node in nodes:
        source = _affine_source(node)
        available.add(node.id)
        if source is None or source.id not in available:
            kept.append(node)
    return kept


def builtin_internals(graph: Graph) -> set[int]:
    """Ids of the nodes made inside a DSL built-in call (`SourceLoc.builtin`) and read only
    inside that call: its internals, not the values it returns (§6.3.2 b)."""
    call = {n.id: (n.loc.builtin if n.loc is not None else "") for n in graph.nodes}
    read_outside = {o.id for o in graph.outputs}
    for node in graph.nodes:
        for s in node.src:
            if call[s.id] and call[node.id] != call[s.id]:
                read_outside.add(s.id)
    return {i for i, c in call.items() if c and i not in read_outside}


def _subsample_stride(outputs: int, pool: int, target: int | None) -> int:
    """n = argmin_n |outputs + ceil(pool / n) - target| (the smaller n on ties)."""
    if target is None or pool == 0:
        return 1
    return min(range(1, pool + 1), key=lambda n: (abs(outputs + math.ceil(pool / n) - target), n))


def _leaf_name(graph: Graph, node: Node) -> str:
    if node.op is Op.AXIS:
        return f"axis {graph.axes[node.arg]}"
    if node.op is Op.PARAM:
        return f"param {node.arg[0]}[{node.arg[1]}]"
    if node.op in (Op.RANDOM, Op.INPUT):
        return f"{node.op.name.lower()} {node.arg}"
    return ""


def _channel(graph: Graph, index: int, node: Node, role: str) -> Channel:
    op = node.op.name.lower()
    leaf = _leaf_name(graph, node)
    return Channel(index, node.id, op, node.dtype.value, role, node.loc, leaf)


def trace_layout(graph: Graph, options: TraceOptions | None = None) -> TraceLayout:
    """The channels `trace_features(graph, options)` returns and the count after each
    reduction. Raises TraceFeaturesError when nothing but the outputs would be left."""
    options = TraceOptions() if options is None else options
    outputs = list(dict.fromkeys(graph.outputs))  # an output repeated is one channel
    output_ids = {n.id for n in outputs}
    nodes = [n for n in graph.nodes if n.id not in output_ids]
    stages = [("nodes (duplicates merged when traced)", len(graph.nodes))]
    nodes = [n for n in nodes if n.op is not Op.CONST]
    stages.append(("without constants", len(outputs) + len(nodes)))
    internal = builtin_internals(graph)
    nodes = [n for n in nodes if n.id not in internal]
    stages.append(("without built-in internals", len(outputs) + len(nodes)))
    nodes = _without_affine(nodes, output_ids)
    stages.append(("without constant offsets and scalings", len(outputs) + len(nodes)))
    iterations = loop_iterations(graph) | python_loop_iterations(graph)
    nodes = [n for n in nodes if n.id not in iterations]
    stages.append(("last iteration of iterative-improvement loops", len(outputs) + len(nodes)))
    if not nodes:
        raise TraceFeaturesError(
            f"program {graph.name!r} has no intermediate values to trace: its outputs are "
            "computed directly from constants, parameters and the pixel coordinates, so a trace "
            "would hold nothing but the output itself; trace a program that computes something"
        )
    stride = _subsample_stride(len(outputs), len(nodes), options.target)
    nodes = nodes[::stride]
    stages.append(
        (f"uniform subsample (every n-th, n = {stride}; outputs kept)", len(outputs) + len(nodes))
    )
    channels = [_channel(graph, i, n, "output") for i, n in enumerate(outputs)]
    k = len(outputs)
    channels += [_channel(graph, k + i, n, "intermediate") for i, n in enumerate(nodes)]
    return TraceLayout(graph.name, options, tuple(channels), tuple(stages), stride, len(outputs))


def branch_masks(graph: Graph, wanted: set[int]) -> dict[int, list[tuple[Node, bool]]]:
    """For each node id in `wanted`: the (condition, branch) of every select whose `branch`
    operand (True: the a of select(c, a, b)) it is computed for alone (every path from it to
    an output passes through that operand)."""
    masks: dict[int, list[tuple[Node, bool]]] = {i: [] for i in wanted}
    for node in graph.nodes:
        if node.op is not Op.SELECT:
            continue
        for slot, taken in ((1, True), (2, False)):
            outside = reached(graph.outputs, frozenset(), (node.id, slot))
            for i in reached([node.src[slot]], frozenset()) - outside:
                if i in masks:
                    masks[i].append((node.src[0], taken))
    return masks


def _as_float(b: GraphBuilder, node: Node) -> Node:
    if node.dtype is DType.BOOL:
        return b.node(Op.SELECT, node, b.const(1.0), b.const(0.0))
    return node


def _zero_filled(b: GraphBuilder, value: Node, conditions, new: dict[int, Node]) -> Node:
    """`value` where every (condition, branch) holds, else 0 (§6.3.1's emulation fill)."""
    mask = None
    for cond, taken in conditions:
        c = new[cond.id] if taken else b.node(Op.NOT, new[cond.id])
        mask = c if mask is None else b.node(Op.AND, mask, c)
    return value if mask is None else b.node(Op.SELECT, mask, value, b.const(0.0))


def trace_features(graph: Graph, options: TraceOptions | None = None) -> Graph:
    """`graph` with one float output per channel of `trace_layout(graph, options)` (outputs
    named by `Channel.name`); under fill="zero", untaken-branch channels are 0."""
    options = TraceOptions() if options is None else options
    layout = trace_layout(graph, options)
    b = GraphBuilder()
    new = copy_into(b, graph)
    kept = {c.node_id for c in layout.channels if c.role == "intermediate"}
    masks = branch_masks(graph, kept) if options.fill == "zero" else {}
    outs = []
    for c in layout.channels:
        value = _as_float(b, new[c.node_id])
        if c.node_id in masks:
            value = _zero_filled(b, value, masks[c.node_id], new)
        outs.append(value)
    return verify(
        Graph(
            f"{graph.name}.trace",
            tuple(outs),
            graph.axes,
            graph.params,
            tuple(c.name for c in layout.channels),
            graph.inputs,
            GraphRecord(),
        )
    )
