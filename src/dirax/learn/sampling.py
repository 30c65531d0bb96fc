"""Rendering a feature program at jittered sample positions: the data source of `dirax.learn`.

Sits on the API layer (`compile.lower_graph`). A learning example is one tile of a program
rendered under one draw of its parameters (the camera, the time): the input is 1 sample per
pixel at a Gaussian sub-pixel offset (σ = 0.3 px, spec §6 / §8.1), the target the mean of
`spp` such samples. Per-pixel offsets are what `transforms.offset` cannot give (it shifts the
whole grid by one parameter), so `jittered_graph` reads them from INPUT fields instead:

    AXIS a  ->  AXIS a + INPUT __learn_shift{a}

and the tile's origin in the program's pixel space is folded into the same shift. The lowered
function is vmapped over a batch of (parameters, shifts), so one call renders a whole batch.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from dirax.compile import lower_graph
from dirax.ir.graph import Graph, copy_into
from dirax.ir.node import GraphBuilder, Node
from dirax.ir.ops import Op
from dirax.ir.regions import without_loops
from dirax.ir.verify import verify

SHIFT_INPUT = "__learn_shift{}"
INPUT_SIGMA = 0.3  # px: the 1-SPP input's Gaussian jitter (spec §6, "σ = 0.3")
BATCH = 4  # cameras per call of the compiled renderer
TARGET_SIGMA = 0.3  # px: the reference uses the same kernel, so the net removes noise only


def jittered_graph(graph: Graph) -> Graph:
    """`graph` with every AXIS leaf shifted by a per-sample INPUT field (one per axis)."""
    if any(n.op is Op.NEIGHBOR for n in graph.nodes):
        raise ValueError(f"graph {graph.name!r} reads neighbouring samples; it cannot be jittered")
    b = GraphBuilder()

    def shifted(node: Node) -> Node | None:
        if node.op is not Op.AXIS:
            return None
        shift = b.leaf(Op.INPUT, SHIFT_INPUT.format(node.arg))
        return b.node(Op.ADD, b.leaf(Op.AXIS, node.arg), shift)

    new = copy_into(b, graph, shifted)
    names = tuple(SHIFT_INPUT.format(a) for a in range(len(graph.axes)))
    return verify(
        Graph(
            f"{graph.name}.jittered",
            tuple(new[o.id] for o in graph.outputs),
            graph.axes,
            graph.params,
            graph.output_names,
            inputs=tuple(graph.inputs) + names,
            record=without_loops(graph.record),  # forward only: no loop gradients needed
        )
    )


@dataclass(frozen=True)
class Camera:
    """Where a tile lies: the program's parameter values and the tile's pixel origin."""

    params: dict[str, np.ndarray]
    origin: tuple[float, float]


class JitteredRenderer:
    """Renders a graph's outputs over (width, height) tiles at per-pixel shifted positions.

    `render(cameras, jitter)` -> (B, H, W, C) float32 for B cameras and jitter (B, H, W, 2)
    in pixels. One jitted, vmapped function per tile size.
    """

    def __init__(self, graph: Graph, width: int, height: int):
        import jax

        self.source = graph
        self.graph = jittered_graph(graph)
        self.width, self.height = width, height
        self.names = [p.name for p in graph.params]
        fn = lower_graph(self.graph, (width, height))

        def one(params, shifts):
            inputs = {SHIFT_INPUT.format(a): shifts[..., a] for a in range(2)}
            fields, _ = fn(params, inputs, np.uint32(0))
            return jax.numpy.moveaxis(fields, 0, -1)

        self._batched = jax.jit(jax.vmap(one))

    def pixel_centres(self, origin) -> np.ndarray:
        """(H, W, 2) shifts that move each grid sample to its pixel centre in program space.

        The grid samples sit at j + 0.5, i + 0.5 already; the origin moves the tile."""
        shift = np.empty((self.height, self.width, 2), np.float32)
        shift[..., 0], shift[..., 1] = origin
        return shift

    def render(self, cameras: list[Camera], jitter: np.ndarray) -> np.ndarray:
        """(B, H, W, C): BATCH cameras per call, the last call padded, so that one compiled
        function serves every batch size."""
        outs = []
        for i in range(0, len(cameras), BATCH):
            part = list(cameras[i : i + BATCH])
            shifts = np.stack([self.pixel_centres(c.origin) for c in part]) + jitter[i : i + BATCH]
            n = len(part)
            part += [part[-1]] * (BATCH - n)
            shifts = np.concatenate([shifts, np.repeat(shifts[-1:], BATCH - n, axis=0)])
            params = {
                name: np.stack([np.asarray(c.params[name], np.float32).reshape(-1) for c in part])
                for name in self.names
            }
            outs.append(np.asarray(self._batched(params, shifts.astype(np.float32)))[:n])
        return np.concatenate(outs)

    def supersampled(self, cameras, spp: int, rng: np.random.Generator, sigma=TARGET_SIGMA):
        """The mean of `spp` jittered renders per camera: the reference image."""
        acc = np.zeros((len(cameras), self.height, self.width, len(self.graph.outputs)))
        for _ in range(spp):
            jitter = sigma * rng.standard_normal((len(cameras), self.height, self.width, 2))
            acc += self.render(cameras, jitter)
        return (acc / spp).astype(np.float32)


_RENDERERS: OrderedDict[tuple, JitteredRenderer] = OrderedDict()
RENDERERS_KEPT = 8


def renderer(graph: Graph, width: int, height: int) -> JitteredRenderer:
    """A JitteredRenderer for `graph` at (width, height), compiled once per process: a resumed
    run, or the three splits of one, reuse it. Keyed by the graph object (programs cache
    their graphs), the last RENDERERS_KEPT kept."""
    key = (id(graph), width, height)
    hit = _RENDERERS.get(key)
    if hit is not None and hit.source is graph:
        _RENDERERS.move_to_end(key)
        return hit
    made = _RENDERERS[key] = JitteredRenderer(graph, width, height)
    while len(_RENDERERS) > RENDERERS_KEPT:
        _RENDERERS.popitem(last=False)
    return made
