"""Loop perforation (an IR -> IR pass): a program's loops run N of their iterations.

The simplified shaders of ch. 6 §6.5.2 (spec §8.2) are made by loop perforation [119]: the
loop stops early and what comes after it reads the values its variables had then. The IR has
no loop op; a Python loop is unrolled when traced, and its loop-carried variables are runs of
nodes on one source line, each updating the one before (`trace_loops.unrolled_loops`). With
X_1 ... X_B the values of one variable after each of the B iterations (B, the loop's bound),
keeping N < B iterations is the substitution, for every variable of the loop,

    X_B  ->  X_N      (every use after the loop reads the value after iteration N)

after which iterations N+1 ... B are read by nothing and leave the graph. Everything else
stays as written, the constants included: a loop body's `count > ITERATIONS - 0.5` after
the loop still compares with the full bound, as the chapter's simplified Mandelbrot keeps
`niters_float = 20` for its palette (spec §8.2 [C]). Values are aligned from the last
iteration (a variable whose first update folded into a constant has one element less).

`Program.derive(keep_iterations=N)` applies it as a step of a derived program (`Perforate`).
"""

from __future__ import annotations

from dataclasses import dataclass

from dirax.errors import DiraxError
from dirax.ir.graph import Graph, ParamSpec, copy_node, topo_order
from dirax.ir.node import GraphBuilder, Node
from dirax.ir.regions import copy_loops, march_loops
from dirax.ir.verify import verify
from dirax.transforms.trace_loops import MIN_ITERATIONS, unrolled_loops


class PerforationError(DiraxError):
    """A program cannot be perforated as asked (no loop, or N not below its bound)."""


def _any_run(chain) -> bool:
    """Every run of updates on one line long enough to be a loop's (perforation keeps no
    feedback test: a sum of octaves is a loop worth shortening too)."""
    return len(chain.elements) >= MIN_ITERATIONS


def loop_bounds(graph: Graph) -> list[tuple[int, int]]:
    """(lowest N, bound B) of each Python loop of `graph`: B its longest carried variable's
    run; N the first iteration whose value every variable's run holds (a variable whose
    first update folded, such as `count = 0.0 + ...`, starts one iteration later)."""
    return [
        (max(b - len(c.elements) + 1 for c in loop), b)
        for loop in unrolled_loops(graph, _any_run)
        for b in [max(len(c.elements) for c in loop)]
    ]


def _replacements(graph: Graph, keep: int) -> dict[int, Node]:
    """Old id of each variable's last value -> its value after iteration `keep`."""
    loops = unrolled_loops(graph, _any_run)
    if not loops:
        raise PerforationError(
            f"program {graph.name!r} has no loop to perforate (no Python loop of at least "
            f"{MIN_ITERATIONS} iterations updating a variable, unrolled when traced); "
            "simplify a program with a bounded loop, such as mandelbrot"
        )
    bounds = loop_bounds(graph)
    lowest, highest = max(lo for lo, _ in bounds), min(b for _, b in bounds) - 1
    if not lowest <= keep <= highest:
        listing = ", ".join(str(b) for _, b in bounds)
        raise PerforationError(
            f"--keep-iterations must be between {lowest} and {highest} for {graph.name!r} "
            f"(its loop bound: {listing} iterations), got {keep}: a perforated loop keeps "
            "fewer iterations than it has, and at least one"
        )
    out: dict[int, Node] = {}
    for loop, (_, bound) in zip(loops, bounds, strict=True):
        for chain in loop:
            out[chain.elements[-1].id] = chain.elements[len(chain.elements) - 1 - (bound - keep)]
    return out


def perforated(graph: Graph, keep: int) -> Graph:
    """`graph` with every Python loop stopped after `keep` iterations (see the module)."""
    replace = _replacements(graph, keep)
    builder = GraphBuilder()
    loop_nodes = [n for loop in march_loops(graph) for n in loop.nodes()]
    new: dict[int, Node] = {}
    # creation order: X_N was made before X_B, so its copy is there when X_B is met
    for node in sorted(topo_order((*graph.outputs, *loop_nodes)), key=lambda n: n.id):
        target = replace.get(node.id)
        new[node.id] = new[target.id] if target is not None else copy_node(builder, node, new)
    record = copy_loops(builder, graph, new)
    outputs = tuple(new[o.id] for o in graph.outputs)
    return verify(
        Graph(
            f"{graph.name}+keep{keep}",
            outputs,
            graph.axes,
            graph.params,
            graph.output_names,
            inputs=graph.inputs,
            record=record,
        )
    )


@dataclass(frozen=True)
class Perforate:
    """The pass as a step of a derived program: `apply(graph)`; it adds no parameters."""

    keep: int

    @property
    def params(self) -> tuple[ParamSpec, ...]:
        return ()

    def apply(self, graph: Graph) -> Graph:
        return perforated(graph, self.keep)
