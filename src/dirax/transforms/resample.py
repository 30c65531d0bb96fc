"""Draw a program over another grid: AXIS a -> AXIS a * s[a] (an IR -> IR pass).

`Program.derive(size=(w, h))` draws a program whose defaults are laid out for W0 x H0 pixels
on a w x h grid. Pixel (i, j) of the new grid is sampled at its centre x = j + 0.5, and the
picture must be the same, so it reads the original at x * W0 / w:

    f_new(x, y) = f(x * sx, y * sy),    sx = W0 / w,  sy = H0 / h.

Parameters are unchanged (still in the layout's pixels). An axis with s = 1 stays as it is
(the builder folds x * 1 to x). A ray-marching loop's record holds the SDF's derivatives by
the axes (`fx0`, `fx1`, taken at trace time), and by the chain rule

    d f_new / dx = sx * (d f / dx)(x * sx),

so each is multiplied by its axis' scale, as tracing through x * sx would have. The result is
node for node the graph that tracing the wrapper `lambda x, y, p: fn(x * sx, y * sy, p)`
gives (see `substitute.py`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from dirax.ir.graph import Graph, ParamSpec
from dirax.ir.node import Node
from dirax.ir.ops import Op
from dirax.ir.regions import MarchLoop
from dirax.transforms.substitute import substituted, trace_start


def resampled(graph: Graph, scales: tuple[float, ...]) -> Graph:
    """`graph` with every axis coordinate multiplied by its scale (one per axis)."""
    if len(scales) != len(graph.axes):
        raise ValueError(f"one scale per axis {graph.axes}, got {scales}")
    builder = trace_start(graph, graph.params)
    # AXIS a -> AXIS a * s_a, built in axis order, before anything else (as the wrapper did)
    scaled = [
        builder.node(Op.MUL, builder.leaf(Op.AXIS, a), builder.const(float(s)))
        for a, s in enumerate(scales)
    ]

    def leaf(node: Node) -> Node | None:
        return scaled[node.arg] if node.op is Op.AXIS else None

    def record(loop: MarchLoop) -> MarchLoop:
        def chained(fx):  # d/dx -> s * d/dx, per axis
            pairs = zip(fx, scales, strict=True)
            return tuple(builder.node(Op.MUL, d, builder.const(s)) for d, s in pairs)

        return replace(loop, fx0=chained(loop.fx0), fx1=chained(loop.fx1))

    return substituted(builder, graph, leaf, graph.name, graph.params, record)


@dataclass(frozen=True)
class Resample:
    """The pass as a step of a derived program: `apply(graph)`; it adds no parameters."""

    scales: tuple[float, ...]

    @property
    def params(self) -> tuple[ParamSpec, ...]:
        return ()

    def apply(self, graph: Graph) -> Graph:
        return resampled(graph, self.scales)
