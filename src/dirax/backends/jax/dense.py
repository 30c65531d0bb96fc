"""The dense JAX lowering: every output at every sample, one jitted function per (graph, grid).

The graph is traced once per tile through the shared loop (`common.run_graph`) with the JAX
table (`jax.lowering`) and `TileLeaves` reading leaves and NEIGHBOR over the tile. Large grids
are cut into fixed-size tiles mapped with `lax.map`, so memory stays bounded; each tile carries
a halo as wide as the graph's stencil radius, so neighbour reads stay exact. Parameters are
ordinary inputs of the jitted function, so `jax.vmap` over a batch of parameter dicts works.
Summed outputs are reduced inside each tile, never stored as fields.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import jax
import jax.numpy as jnp
import numpy as np

from dirax.analysis import stencil_radius
from dirax.backends.common import check_supported, output_roles, run_graph
from dirax.backends.grid import Grid, plan_tile_shape
from dirax.backends.jax.lowering import LOWERING, SUPPORTED, barriers_for
from dirax.ir.graph import Graph, sums_of
from dirax.ir.node import Node
from dirax.ir.ops import DType
from dirax.ir.semantics import hash_uniform

DEFAULT_TILE_SAMPLES = 2**20
# Graphs of many nodes (gradient graphs) keep many per-sample values alive at once: tiles of
# 2^15 samples keep them near the cache. Measured on olympic_rings at 960x640 (2-core CPU):
# the Aδ vjp (4435 nodes) takes 156 ms at 2^15 against 193 ms in one tile, while the
# forward (253 nodes) is fastest in one tile (2.1 ms; 4.6 ms at 2^15).
LARGE_GRAPH_NODES = 1000
LARGE_GRAPH_TILE_SAMPLES = 2**15
# Many summed outputs (a gradient's parameter components) are reduced side by side: one tile
# of 2^20 samples runs them out of the cache. Measured on olympic_rings at 960x640: the AD vjp
# (80 sums) takes 6.8 ms in tiles of 2^18 against 16.7 ms in one tile.
MANY_SUMS = 16
MANY_SUMS_TILE_SAMPLES = 2**18


def auto_tile_samples(graph: Graph) -> int:
    """The tile size `lower_dense` uses when none is given: smaller tiles for large graphs and
    for graphs with many summed outputs."""
    if len(graph.nodes) >= LARGE_GRAPH_NODES:
        return LARGE_GRAPH_TILE_SAMPLES
    if len(sums_of(graph).outputs) >= MANY_SUMS:
        return MANY_SUMS_TILE_SAMPLES
    return DEFAULT_TILE_SAMPLES


def axis_index(region_shape, origin, axis):
    """The int32 sample indices along `axis` over a region starting at `origin`, shaped to
    broadcast over the region's array shape."""
    k = len(region_shape)
    shape = [1] * k
    shape[k - 1 - axis] = region_shape[axis]
    return (origin[axis] + jnp.arange(region_shape[axis], dtype=jnp.int32)).reshape(shape)


def _shift(value, k: int, axis: int, offset: int):
    """value at index i + offset along `axis`, clamped at the region's edge (by slicing, not a
    gather, so XLA can keep it a cheap copy)."""
    dim = k - 1 - axis
    if value.ndim == 0 or value.shape[dim] == 1:
        return value
    n = value.shape[dim]
    if abs(offset) >= n:
        edge = jax.lax.slice_in_dim(
            value, n - 1 if offset > 0 else 0, n if offset > 0 else 1, axis=dim
        )
        return jnp.repeat(edge, n, axis=dim)
    if offset > 0:
        body = jax.lax.slice_in_dim(value, offset, n, axis=dim)
        edge = jax.lax.slice_in_dim(value, n - 1, n, axis=dim)
        return jnp.concatenate([body, jnp.repeat(edge, offset, axis=dim)], axis=dim)
    body = jax.lax.slice_in_dim(value, 0, n + offset, axis=dim)
    edge = jax.lax.slice_in_dim(value, 0, 1, axis=dim)
    return jnp.concatenate([jnp.repeat(edge, -offset, axis=dim), body], axis=dim)


@dataclass(frozen=True)
class TileLeaves:
    """The dense leaf reader (`common.LeafReader`): every sample of a region of `region_shape`
    whose first sample has index `origin`; `inputs` are windows over that region."""

    region_shape: tuple[int, ...]
    origin: list
    params: dict
    inputs: dict
    seed: object

    def const(self, value, dtype: DType):
        return jnp.asarray(value, dtype=jnp.bool_ if dtype is DType.BOOL else jnp.float32)

    def axis(self, axis: int):
        return axis_index(self.region_shape, self.origin, axis).astype(jnp.float32) + 0.5

    def param(self, name: str, index: int):
        return self.params[name][index]

    def input(self, name: str):
        return self.inputs[name]

    def random(self, stream: int):
        indices = [
            jax.lax.bitcast_convert_type(axis_index(self.region_shape, self.origin, a), jnp.uint32)
            for a in range(len(self.region_shape))
        ]
        return hash_uniform(jnp, indices, stream, self.seed)

    def neighbor(self, node: Node, values):
        return _shift(values[node.src[0].id], len(self.region_shape), *node.arg)


def region_values(graph: Graph, region_shape, origin, params, inputs, seed):
    """All outputs of `graph` over one region whose first sample has index `origin`, each
    broadcast to the region's array shape."""
    reader = TileLeaves(tuple(region_shape), origin, params, inputs, seed)
    values = run_graph(graph, reader, LOWERING, barriers_for(graph))
    array_shape = tuple(reversed(region_shape))
    return [jnp.broadcast_to(values[o.id], array_shape).astype(jnp.float32) for o in graph.outputs]


def lower_region(graph: Graph, region_shape):
    """A jitted `fn(params, origin, seed) -> (outputs, *array shape)` float32 array: every
    output of `graph` over a region of `region_shape` samples (axis order) whose first sample
    has grid index `origin` (an int32 vector, one per axis). AXIS and RANDOM read the global
    index, so blocks of a grid give the values the whole grid gives there."""
    check_supported(graph, SUPPORTED, "jax")
    shape = tuple(region_shape)

    def run(params, origin, seed):
        return jnp.stack(region_values(graph, shape, origin, params, {}, seed))

    return jax.jit(run)


def _pad_input(field, grid: Grid, before, after):
    """Zero-pad a field laid out over `grid` by `before`/`after` samples per axis."""
    widths = [(before[a], after[a]) for a in reversed(range(len(grid.shape)))]
    return jnp.pad(jnp.asarray(field, dtype=jnp.float32), widths)


@dataclass(frozen=True)
class TilePlan:
    """How `lower_dense` cuts the evaluated region (the grid padded by the summed outputs'
    `pad`) into `counts` tiles of `tile` samples per axis, each evaluated over `ext_tile`
    (itself plus `halo`); `starts` lists each tile's first index (row-major), the slices cut
    a tile's window back to the tile and the assembled fields back to the grid."""

    grid: Grid
    region: Grid
    pad: tuple[int, ...]
    halo: tuple[int, ...]
    tile: tuple[int, ...]
    counts: list[int]
    ext_tile: tuple[int, ...]
    covered: list[int]
    starts: np.ndarray
    tile_inner: tuple[slice, ...]
    grid_inner: tuple[slice, ...]
    # every tile lies inside the region (none overhangs its end)
    exact_cover: bool


def plan_tiles(graph: Graph, shape: tuple[int, ...], tile_samples: int) -> TilePlan:
    """The tiles of `graph`'s evaluated region over `shape` samples, each at most
    `tile_samples` samples."""
    grid = Grid(tuple(shape))
    _, _, pad = output_roles(graph)
    region = grid.extended(pad)
    halo = stencil_radius(graph)
    tile = plan_tile_shape(region.shape, tile_samples)
    counts = [math.ceil(n / t) for n, t in zip(region.shape, tile, strict=True)]
    covered = [c * t for c, t in zip(counts, tile, strict=True)]
    starts = np.stack(
        np.meshgrid(*[np.arange(c) * t for c, t in zip(counts, tile, strict=True)], indexing="ij"),
        axis=-1,
    ).reshape(-1, len(shape))
    return TilePlan(
        grid,
        region,
        pad,
        halo,
        tile,
        counts,
        ext_tile=tuple(t + 2 * h for t, h in zip(tile, halo, strict=True)),
        covered=covered,
        starts=starts,
        tile_inner=tuple(
            slice(h, h + t) for h, t in zip(reversed(halo), reversed(tile), strict=True)
        ),
        grid_inner=tuple(
            slice(p, p + n) for p, n in zip(reversed(pad), reversed(grid.shape), strict=True)
        ),
        exact_cover=all(c == n for c, n in zip(covered, region.shape, strict=True)),
    )


@lru_cache(maxsize=64)
def lower_dense(graph: Graph, shape: tuple[int, ...], tile_samples: int | None = None):
    """`lower`'s contract, evaluating every output at every sample, tile by tile."""
    check_supported(graph, SUPPORTED, "jax")
    if tile_samples is None:
        tile_samples = auto_tile_samples(graph)
    plan = plan_tiles(graph, shape, tile_samples)
    grid, region, pad, halo, tile = plan.grid, plan.region, plan.pad, plan.halo, plan.tile
    field_ids, sum_ids, _ = output_roles(graph)
    k = len(shape)

    def summed(out, start):
        if plan.exact_cover:
            return jnp.sum(out)
        inside = True  # the samples of the tile that lie inside the region
        for a in range(k):
            inside = inside & (axis_index(tile, start, a) < region.shape[a])
        return jnp.sum(jnp.where(inside, out, 0.0))

    def fn(params, inputs, seed):
        params = {name: jnp.asarray(v, dtype=jnp.float32).reshape(-1) for name, v in params.items()}
        seed = jnp.asarray(seed, dtype=jnp.uint32)
        # every input padded so that each tile's extended window lies inside it
        before = [p + h for p, h in zip(pad, halo, strict=True)]
        after = [
            c - n + p + h for c, n, p, h in zip(plan.covered, grid.shape, pad, halo, strict=True)
        ]
        padded = {name: _pad_input(v, grid, before, after) for name, v in inputs.items()}

        def one_tile(start):
            origin = [start[a] + region.origin[a] - halo[a] for a in range(k)]
            window = {
                name: jax.lax.dynamic_slice(
                    v, [start[a] for a in reversed(range(k))], tuple(reversed(plan.ext_tile))
                )
                for name, v in padded.items()
            }
            values = region_values(graph, plan.ext_tile, origin, params, window, seed)
            outs = [o[plan.tile_inner] for o in values]
            # one stacked field result: XLA gives each separate output its own fusion
            fields = jnp.stack([outs[i] for i in field_ids]) if field_ids else jnp.zeros(0)
            # sums reduce each output where it is computed, never storing it as a field
            sums = jnp.stack([summed(outs[i], start) for i in sum_ids]) if sum_ids else jnp.zeros(0)
            return fields, sums

        if len(plan.starts) == 1:
            tile_fields, tile_sums = one_tile(jnp.asarray(plan.starts[0], dtype=jnp.int32))
            tile_fields, tile_sums = tile_fields[:, None], tile_sums[None]
        else:
            tile_fields, tile_sums = jax.lax.map(one_tile, jnp.asarray(plan.starts, jnp.int32))
            tile_fields = jnp.moveaxis(tile_fields, 0, 1)
        fields = None
        if field_ids:
            fields = _assemble(tile_fields, plan.counts, tile)[(slice(None), *plan.grid_inner)]
        sums = jnp.sum(tile_sums, axis=0) if sum_ids else None
        return fields, sums

    return jax.jit(fn)


def _assemble(stacked, counts, tile):
    """(outputs, tiles, *tile array shape) -> (outputs, *covered region); tiles row-major."""
    k = len(counts)
    n_out = stacked.shape[0]
    if math.prod(counts) == 1:
        return stacked[:, 0]
    # tiles were enumerated with axis 0 slowest; array dims hold axes in reverse order
    blocks = stacked.reshape(n_out, *counts, *reversed(tile))
    # interleave: for array dim d (axis k-1-d) put its tile count next to its tile size
    order = [0]
    for d in range(k):
        axis = k - 1 - d
        order += [1 + axis, 1 + k + d]
    covered = [c * t for c, t in zip(reversed(counts), reversed(tile), strict=True)]
    return jnp.transpose(blocks, order).reshape(n_out, *covered)
