"""The NumPy reference interpreter: the definition of dirax semantics.

A plain loop over the linearized graph (`graph.nodes`), looking each op up in the semantics
table; leaves and NEIGHBOR read the grid. Every other backend is tested against this one. It
runs in float32 or float64, processes large grids tile by tile, and frees each intermediate
value after its last use so memory stays bounded.
"""

from __future__ import annotations

import numpy as np

from dirax.analysis import stencil_radius
from dirax.backends.grid import Grid, crop, plan_tile_shape, tiles, window
from dirax.errors import NonFiniteError, warn_user
from dirax.ir.graph import Graph, sums_of
from dirax.ir.node import Node
from dirax.ir.ops import DType, Op
from dirax.ir.semantics import SEMANTICS, hash_uniform

DEFAULT_TILE_SAMPLES = 2**18


class NonFiniteWarning(UserWarning):
    """A program produced NaN or Inf somewhere; run with check=True to find the node."""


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


def _leaf(node: Node, region: Grid, params, inputs, seed: int, dtype) -> np.ndarray:
    op = node.op
    if op is Op.CONST:
        return np.asarray(node.arg, dtype=np.bool_ if node.dtype is DType.BOOL else dtype)
    if op is Op.AXIS:
        return (_axis_index(region, node.arg) + 0.5).astype(dtype)
    if op is Op.PARAM:
        name, index = node.arg
        return np.asarray(params[name][index], dtype=dtype)
    if op is Op.INPUT:
        return np.asarray(inputs[node.arg], dtype=dtype)
    if op is Op.RANDOM:
        indices = [
            _axis_index(region, a).astype(np.int64).astype(np.uint32)
            for a in range(len(region.shape))
        ]
        return hash_uniform(np, indices, node.arg, seed).astype(dtype)
    raise AssertionError(op)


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
    inputs = inputs or {}
    nodes = graph.nodes
    last_use = {}
    for i, node in enumerate(nodes):
        for s in node.src:
            last_use[s.id] = i
    keep = {o.id for o in graph.outputs}
    values: dict[int, np.ndarray] = {}
    with np.errstate(all="ignore"):
        for i, node in enumerate(nodes):
            if not node.src:
                value = _leaf(node, region, params, inputs, seed, dtype)
            elif node.op is Op.NEIGHBOR:
                value = _shift(values[node.src[0].id], region, *node.arg)
            else:
                value = SEMANTICS[node.op](*[values[s.id] for s in node.src])
                if node.dtype is DType.FLOAT:
                    value = np.asarray(value, dtype=dtype)
            values[node.id] = value
            if not keep_all:
                for sid in {s.id for s in node.src}:
                    if last_use[sid] == i and sid not in keep:
                        del values[sid]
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


def evaluate(
    graph: Graph,
    shape: tuple[int, ...],
    params: dict[str, np.ndarray],
    inputs: dict[str, np.ndarray] | None = None,
    seed: int = 0,
    dtype=np.float32,
    tile_samples: int = DEFAULT_TILE_SAMPLES,
    check: bool = False,
) -> Evaluation:
    """Evaluate `graph` over a grid of `shape` samples (axis order), tile by tile.

    Summed outputs (graph.record.sums.outputs) are added up over the grid padded by
    graph.record.sums.pad; the others come back as arrays of the grid's array shape.
    """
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


def warn_if_nonfinite(graph: Graph, fields, sums) -> None:
    bad = sum(int(np.size(f) - np.isfinite(f).sum()) for f in [*fields, *sums])
    if bad:
        warn_user(
            f"program {graph.name!r} produced NaN/Inf at {bad} samples; "
            "run with check=True (CLI: --check) to find the node that produced them",
            NonFiniteWarning,
        )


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
