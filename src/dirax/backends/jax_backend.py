"""The JAX backend: lowers a graph to one jitted function per (graph, grid size).

A lowering table maps each op to a `jax.numpy` call; the graph is walked once at trace time,
so XLA sees a flat elementwise program and fuses it. XLA fuses a value into every consumer
that reads it, recomputing it in each; on a gradient graph, where thousands of values are read
many times, that duplication grows the program ~30x (80 s compiles, 20x slower calls). So each
value that is shared and costly to recompute is materialized behind a fusion barrier
(`_barrier`). Large grids are cut into fixed-size tiles
mapped with `lax.map`, so memory stays bounded; each tile carries a halo as wide as the
graph's stencil radius, so neighbour reads stay exact. Parameters are ordinary inputs of the
jitted function, so `jax.vmap` over a batch of parameter dicts works.

An Aδ gradient graph that carries a flip-free record (`ir.flip_free`) is lowered sparsely
instead (`backends.jax_sparse`): its cheap AD twin over the grid, the full graph only at the
samples where a jump is sampled.
"""

from __future__ import annotations

import math
from functools import lru_cache

import jax
import jax.numpy as jnp
import numpy as np

from dirax.analysis import stencil_radius
from dirax.backends import numpy_ref
from dirax.backends.common import check_supported
from dirax.backends.grid import Grid, plan_tile_shape
from dirax.backends.numpy_ref import Evaluation, output_roles, warn_if_nonfinite
from dirax.errors import check_seed
from dirax.ir.flip_free import flip_free_of
from dirax.ir.graph import Graph, sums_of
from dirax.ir.ops import LEAF, DType, Op
from dirax.ir.semantics import hash_uniform, pointwise_table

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
    """The tile size `lower` uses when none is given: smaller tiles for large graphs and for
    graphs with many summed outputs."""
    if len(graph.nodes) >= LARGE_GRAPH_NODES:
        return LARGE_GRAPH_TILE_SAMPLES
    if len(sums_of(graph).outputs) >= MANY_SUMS:
        return MANY_SUMS_TILE_SAMPLES
    return DEFAULT_TILE_SAMPLES


# Below this many samples the sparse Aδ lowering loses to the dense one (its chunk of flagged
# samples has a fixed cost): on olympic_rings the Aδ vjp at 120x80 takes 3.4 ms sparse against
# 2.8 ms dense, at 240x160 about 3 ms against 9 ms.
SPARSE_MIN_SAMPLES = 2**14

# A value read by several nodes is materialized once its unmaterialized cone holds this many
# ops: below, recomputing it in registers beats a round trip through memory (measured on the
# 10-ring program: 8-16 keeps the forward render at full speed and its Aδ graph fast).
BARRIER_COST = 12


# The lowering table: the semantics table's own definitions, over jax.numpy.
LOWERING = pointwise_table(jnp)
# Lowered by `_region_values` itself because they need the grid.
GRID_OPS = LEAF | frozenset({Op.NEIGHBOR})
SUPPORTED = frozenset(LOWERING) | GRID_OPS


def _axis_index(region_shape, origin, axis):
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


def _never():
    """A false predicate XLA cannot fold (a draw in [0, 1) compared with -1) and that `vmap`
    never batches (it reads no input), so a `lax.cond` on it stays a real conditional."""
    return jax.lax.rng_uniform(jnp.float32(0.0), jnp.float32(1.0), ()) < -1.0


def _barrier(value, never):
    """`value`, materialized: XLA does not fuse across a conditional's boundary, so consumers
    read the buffer instead of each recomputing the value. Both branches have value's type;
    the first never runs."""
    return jax.lax.cond(never, jnp.zeros_like, lambda v: v, value)


@lru_cache(maxsize=64)
def barrier_nodes(graph: Graph) -> frozenset[int]:
    """Ids of the nodes to materialize: read more than once and costing at least
    BARRIER_COST ops to recompute from the nearest materialized values (leaves are free)."""
    uses: dict[int, int] = {}
    for node in graph.nodes:
        for s in node.src:
            uses[s.id] = uses.get(s.id, 0) + 1
    cost: dict[int, int] = {}
    chosen = set()
    for node in graph.nodes:
        if node.op in LEAF:
            cost[node.id] = 0
            continue
        c = 1 + sum(cost[s.id] for s in node.src)
        if uses.get(node.id, 0) > 1 and c >= BARRIER_COST:
            chosen.add(node.id)
            c = 0
        cost[node.id] = c
    return frozenset(chosen)


def _region_values(graph: Graph, region_shape, origin, params, inputs, seed):
    """All outputs of `graph` over one region whose first sample has index `origin`, each
    broadcast to the region's array shape."""
    k = len(region_shape)
    values = {}
    barriers = barrier_nodes(graph)
    never = _never() if barriers else None
    for node in graph.nodes:
        op = node.op
        if op is Op.CONST:
            value = jnp.asarray(
                node.arg, dtype=jnp.bool_ if node.dtype is DType.BOOL else jnp.float32
            )
        elif op is Op.AXIS:
            value = _axis_index(region_shape, origin, node.arg).astype(jnp.float32) + 0.5
        elif op is Op.PARAM:
            name, index = node.arg
            value = params[name][index]
        elif op is Op.INPUT:
            value = inputs[node.arg]
        elif op is Op.RANDOM:
            indices = [
                jax.lax.bitcast_convert_type(_axis_index(region_shape, origin, a), jnp.uint32)
                for a in range(k)
            ]
            value = hash_uniform(jnp, indices, node.arg, seed)
        elif op is Op.NEIGHBOR:
            value = _shift(values[node.src[0].id], k, *node.arg)
        else:
            value = LOWERING[op](*[values[s.id] for s in node.src])
        if node.id in barriers and jnp.ndim(value) > 0:
            value = _barrier(value, never)
        values[node.id] = value
    array_shape = tuple(reversed(region_shape))
    return [jnp.broadcast_to(values[o.id], array_shape).astype(jnp.float32) for o in graph.outputs]


def _pad_input(field, grid: Grid, before, after):
    """Zero-pad a field laid out over `grid` by `before`/`after` samples per axis."""
    widths = [(before[a], after[a]) for a in reversed(range(len(grid.shape)))]
    return jnp.pad(jnp.asarray(field, dtype=jnp.float32), widths)


@lru_cache(maxsize=64)
def lower(graph: Graph, shape: tuple[int, ...], tile_samples: int | None = None):
    """A jitted `fn(params, inputs, seed) -> (fields, sums)` for `graph` over `shape` samples.

    `params` maps each parameter name to an array of its components, `inputs` each INPUT name
    to a field over the grid (array layout), `seed` is the RANDOM seed. `fields` is one array
    (field outputs, *grid array shape) and `sums` one vector (the summed outputs, added up over
    the grid padded by graph.record.sums.pad); either is None when the graph has none.

    A summed Aδ graph with a flip-free record gets the sparse lowering (`jax_sparse`); every
    other graph, and the parts of the sparse one, the dense tiled lowering (`lower_dense`).
    """
    check_supported(graph, SUPPORTED, "jax")
    field_ids, _, pad = output_roles(graph)
    record = flip_free_of(graph)
    large = math.prod(shape) >= SPARSE_MIN_SAMPLES
    if record is not None and large and not field_ids and not any(pad):
        from dirax.backends.jax_sparse import lower_sparse  # it builds on this module

        return lower_sparse(graph, tuple(shape), record, tile_samples)
    return lower_dense(graph, tuple(shape), tile_samples)


@lru_cache(maxsize=64)
def lower_dense(graph: Graph, shape: tuple[int, ...], tile_samples: int | None = None):
    """`lower`'s contract, evaluating every output at every sample, tile by tile."""
    check_supported(graph, SUPPORTED, "jax")
    if tile_samples is None:
        tile_samples = auto_tile_samples(graph)
    grid = Grid(tuple(shape))
    field_ids, sum_ids, pad = output_roles(graph)
    region = grid.extended(pad)
    halo = stencil_radius(graph)
    tile = plan_tile_shape(region.shape, tile_samples)
    counts = [math.ceil(n / t) for n, t in zip(region.shape, tile, strict=True)]
    k = len(shape)
    ext_tile = tuple(t + 2 * h for t, h in zip(tile, halo, strict=True))
    covered = [c * t for c, t in zip(counts, tile, strict=True)]
    starts = np.stack(
        np.meshgrid(*[np.arange(c) * t for c, t in zip(counts, tile, strict=True)], indexing="ij"),
        axis=-1,
    ).reshape(-1, k)
    tile_inner = tuple(slice(h, h + t) for h, t in zip(reversed(halo), reversed(tile), strict=True))
    grid_inner = tuple(
        slice(p, p + n) for p, n in zip(reversed(pad), reversed(grid.shape), strict=True)
    )
    # the samples of a tile's window that lie inside the region (tiles may overhang its end)
    exact_cover = all(c == n for c, n in zip(covered, region.shape, strict=True))

    def summed(out, start):
        if exact_cover:
            return jnp.sum(out)
        inside = True
        for a in range(k):
            inside = inside & (_axis_index(tile, start, a) < region.shape[a])
        return jnp.sum(jnp.where(inside, out, 0.0))

    def fn(params, inputs, seed):
        params = {name: jnp.asarray(v, dtype=jnp.float32).reshape(-1) for name, v in params.items()}
        seed = jnp.asarray(seed, dtype=jnp.uint32)
        # every input padded so that each tile's extended window lies inside it
        before = [p + h for p, h in zip(pad, halo, strict=True)]
        after = [c - n + p + h for c, n, p, h in zip(covered, grid.shape, pad, halo, strict=True)]
        padded = {name: _pad_input(v, grid, before, after) for name, v in inputs.items()}

        def one_tile(start):
            origin = [start[a] + region.origin[a] - halo[a] for a in range(k)]
            window = {
                name: jax.lax.dynamic_slice(
                    v, [start[a] for a in reversed(range(k))], tuple(reversed(ext_tile))
                )
                for name, v in padded.items()
            }
            outs = [
                o[tile_inner] for o in _region_values(graph, ext_tile, origin, params, window, seed)
            ]
            # one stacked field result: XLA gives each separate output its own fusion
            fields = jnp.stack([outs[i] for i in field_ids]) if field_ids else jnp.zeros(0)
            # sums reduce each output where it is computed, never storing it as a field
            sums = jnp.stack([summed(outs[i], start) for i in sum_ids]) if sum_ids else jnp.zeros(0)
            return fields, sums

        if len(starts) == 1:
            tile_fields, tile_sums = one_tile(jnp.asarray(starts[0], dtype=jnp.int32))
            tile_fields, tile_sums = tile_fields[:, None], tile_sums[None]
        else:
            tile_fields, tile_sums = jax.lax.map(one_tile, jnp.asarray(starts, jnp.int32))
            tile_fields = jnp.moveaxis(tile_fields, 0, 1)
        fields = None
        if field_ids:
            fields = _assemble(tile_fields, counts, tile)[(slice(None), *grid_inner)]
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


def evaluate(
    graph: Graph,
    shape: tuple[int, ...],
    params: dict[str, np.ndarray],
    inputs: dict[str, np.ndarray] | None = None,
    seed: int = 0,
    check: bool = False,
    tile_samples: int | None = None,
) -> Evaluation:
    """Run the lowered function and return NumPy arrays (same contract as numpy_ref.evaluate)."""
    fn = lower(graph, tuple(shape), tile_samples)
    fields, sums = fn(params, inputs or {}, np.uint32(check_seed(seed)))
    fields = list(np.asarray(fields)) if fields is not None else []
    sums = list(np.asarray(sums, dtype=np.float64)) if sums is not None else []
    if check and not all(np.isfinite(a).all() for a in [*fields, *sums]):
        # locate the node with the reference interpreter; it raises NonFiniteError
        numpy_ref.evaluate(graph, shape, params, inputs, seed, np.float32, check=True)
    warn_if_nonfinite(graph, fields, sums)
    return Evaluation(fields, sums)
