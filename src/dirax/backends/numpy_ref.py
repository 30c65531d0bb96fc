"""The NumPy reference interpreter: the definition of dirax semantics.

The shared loop over the linearized graph (`common.run_graph`), with the semantics table as
its op table and `RegionLeaves` reading the leaves and NEIGHBOR off the grid. Every other
backend is tested against this one. It runs in float32 or float64, processes large grids tile
by tile, and frees each intermediate value after its last use so memory stays bounded.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dirax.analysis import stencil_radius
from dirax.backends.common import Evaluation, output_roles, run_graph, warn_if_nonfinite

# re-exported: the warning is filtered and documented under this module's name
from dirax.backends.common import NonFiniteWarning as NonFiniteWarning
from dirax.backends.grid import Grid, crop, plan_tile_shape, tiles, window
from dirax.errors import NonFiniteError
from dirax.ir.graph import Graph
from dirax.ir.node import Node
from dirax.ir.ops import DType
from dirax.ir.semantics import SEMANTICS, hash_uniform

DEFAULT_TILE_SAMPLES = 2**18


def _axis_index(region: Grid, axis: int) -> np.ndarray:
    shape = [1] * len(region.shape)
    shape[region.dim(axis)] = region.shape[axis]
    index = region.origin[axis] + np.arange(region.shape[axis], dtype=np.int64)
    return index.reshape(shape)


def _shift(value: np.ndarray, region: Grid, axis: int, offset: int) -> np.ndarray:
    """value at index i + offset along `axis`; clamped to the edge of the evaluated region."""
    dim = region.dim(axis)
    if value.ndim == 0 or value.shape[dim] == 1:
        return value  # constant along this axis
    n = value.shape[dim]
    return np.take(value, np.clip(np.arange(n) + offset, 0, n - 1), axis=dim)


@dataclass(frozen=True)
class RegionLeaves:
    """The reference leaf reader (`common.LeafReader`): every sample of `region` at once, in
    `dtype`; `inputs` are laid out over `region` already."""

    region: Grid
    params: dict[str, np.ndarray]
    inputs: dict[str, np.ndarray]
    seed: int
    dtype: np.dtype

    def const(self, value, dtype: DType) -> np.ndarray:
        return np.asarray(value, dtype=np.bool_ if dtype is DType.BOOL else self.dtype)

    def axis(self, axis: int) -> np.ndarray:
        return (_axis_index(self.region, axis) + 0.5).astype(self.dtype)

    def param(self, name: str, index: int) -> np.ndarray:
        return np.asarray(self.params[name][index], dtype=self.dtype)

    def input(self, name: str) -> np.ndarray:
        return np.asarray(self.inputs[name], dtype=self.dtype)

    def random(self, stream: int) -> np.ndarray:
        indices = [
            _axis_index(self.region, a).astype(np.int64).astype(np.uint32)
            for a in range(len(self.region.shape))
        ]
        return hash_uniform(np, indices, stream, self.seed).astype(self.dtype)

    def neighbor(self, node: Node, values) -> np.ndarray:
        return _shift(values[node.src[0].id], self.region, *node.arg)


def evaluate_region(
    graph: Graph,
    region: Grid,
    params: dict[str, np.ndarray],
    inputs: dict[str, np.ndarray] | None = None,
    seed: int = 0,
    dtype=np.float32,
    keep_all: bool = False,
) -> tuple[list[np.ndarray], dict[int, np.ndarray]]:
    """Evaluate every output over `region` (halo included). Returns (outputs, kept values).

    `inputs` fields must already be laid out over `region`. With keep_all, every node's value
    is returned too (for locating NaNs); otherwise values are freed after their last use.
    """
    reader = RegionLeaves(region, params, inputs or {}, seed, np.dtype(dtype))

    def cast(node: Node, value):
        return np.asarray(value, dtype=dtype) if node.dtype is DType.FLOAT else value

    with np.errstate(all="ignore"):
        values = run_graph(graph, reader, SEMANTICS, cast, free_dead=not keep_all)
    outs = [np.broadcast_to(values[o.id], region.array_shape) for o in graph.outputs]
    return outs, values if keep_all else {}


def first_nonfinite_node(graph: Graph, values: dict[int, np.ndarray], bad: np.ndarray) -> Node:
    """The first node (sources before users) that is NaN/Inf at some sample where `bad` is set."""
    for node in graph.nodes:
        if node.dtype is DType.FLOAT:
            value = np.broadcast_to(values[node.id], bad.shape)
            if np.any(~np.isfinite(value) & bad):
                return node
    raise AssertionError("no node is non-finite where the output is")


def nonfinite_message(graph: Graph, node: Node, count: int) -> str:
    where = f" (created at {node.loc})" if node.loc else ""
    return (
        f"program {graph.name!r} produced NaN/Inf at {count} samples; the first node to do so is "
        f"{node.op.name.lower()} %{node.id}{where}. Guard the operation (e.g. dx.max(v, 1e-8) "
        "before dx.log or dx.sqrt, or dx.select around a division)."
    )


def _raise_nonfinite(graph, region, params, inputs, seed, dtype) -> None:
    outs, values = evaluate_region(graph, region, params, inputs, seed, dtype, keep_all=True)
    bad = np.zeros(region.array_shape, dtype=bool)
    for out in outs:
        bad |= ~np.isfinite(out)
    node = first_nonfinite_node(graph, values, bad)
    raise NonFiniteError(nonfinite_message(graph, node, int(bad.sum())))


def evaluate(
    graph: Graph,
    shape: tuple[int, ...],
    params: dict[str, np.ndarray],
    inputs: dict[str, np.ndarray] | None = None,
    *,
    seed: int = 0,
    check: bool = False,
    dtype=None,
    tile_samples: int = DEFAULT_TILE_SAMPLES,
) -> Evaluation:
    """Evaluate `graph` over a grid of `shape` samples (axis order), tile by tile, in `dtype`
    (float32 when None; float64 for reference values).

    Summed outputs (graph.record.sums.outputs) are added up over the grid padded by
    graph.record.sums.pad; the others come back as arrays of the grid's array shape.
    """
    dtype = np.dtype(np.float32 if dtype is None else dtype)
    grid = Grid(tuple(shape))
    field_ids, sum_ids, pad = output_roles(graph)
    region = grid.extended(pad)
    halo = stencil_radius(graph)
    fields = [np.zeros(grid.array_shape, dtype=dtype) for _ in field_ids]
    sums = [np.zeros((), dtype=np.float64) for _ in sum_ids]
    params = {k: np.asarray(v, dtype=dtype).reshape(-1) for k, v in params.items()}
    for tile in tiles(region, plan_tile_shape(region.shape, tile_samples)):
        ext = tile.extended(halo)
        tile_inputs = {k: window(np.asarray(v), grid, ext) for k, v in (inputs or {}).items()}
        outs, _ = evaluate_region(graph, ext, params, tile_inputs, seed, dtype)
        outs = [crop(o, ext, tile) for o in outs]
        if check and not all(np.isfinite(o).all() for o in outs):
            _raise_nonfinite(graph, ext, params, tile_inputs, seed, dtype)
        inner = _intersect(tile, grid)
        for dst, i in zip(fields, field_ids, strict=True):
            if inner is not None:
                _paste(dst, grid, crop(outs[i], tile, inner), inner)
        for j, i in enumerate(sum_ids):
            sums[j] = sums[j] + np.sum(outs[i], dtype=np.float64)
    warn_if_nonfinite(graph, fields, sums)
    return Evaluation(fields, sums)


def _intersect(a: Grid, b: Grid) -> Grid | None:
    lo = [max(x, y) for x, y in zip(a.origin, b.origin, strict=True)]
    hi = [
        min(x + n, y + m) for x, n, y, m in zip(a.origin, a.shape, b.origin, b.shape, strict=True)
    ]
    if any(h <= l for l, h in zip(lo, hi, strict=True)):
        return None
    return Grid(tuple(h - l for l, h in zip(lo, hi, strict=True)), tuple(lo))


def _paste(dst: np.ndarray, grid: Grid, values: np.ndarray, inner: Grid) -> None:
    index = []
    for axis in reversed(range(len(grid.shape))):
        start = inner.origin[axis] - grid.origin[axis]
        index.append(slice(start, start + inner.shape[axis]))
    dst[tuple(index)] = values
