"""The JAX backend: lowers a graph to one jitted function per (graph, grid size).

`lower` picks the lowering: an Aδ gradient graph that carries a flip-free record
(`ir.flip_free`) is lowered sparsely (`jax.sparse`: its cheap AD twin over the grid, the full
graph only at the samples where a jump is sampled); every other graph, and the parts of the
sparse one, densely (`jax.dense`: every sample, tile by tile). Both trace the graph through the
shared loop (`common.run_graph`) with the lowering table and fusion barriers of `jax.lowering`.
`evaluate` is the backend contract every backend shares (`backends.common.Evaluation`).

Modules import one way: lowering <- dense <- sparse <- this package.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from dirax.backends import numpy_ref
from dirax.backends.common import Evaluation, check_supported, output_roles, warn_if_nonfinite
from dirax.backends.jax import sparse
from dirax.backends.jax.dense import lower_dense
from dirax.backends.jax.lowering import (
    BARRIER_COST,
    LOWERING,
    SUPPORTED,
    barrier,
    barrier_nodes,
    opaque_false,
)
from dirax.errors import DiraxError, check_seed
from dirax.ir.flip_free import flip_free_of
from dirax.ir.graph import Graph

__all__ = [
    "BARRIER_COST",
    "LOWERING",
    "SPARSE_MIN_SAMPLES",
    "SUPPORTED",
    "barrier",
    "barrier_nodes",
    "evaluate",
    "lower",
    "lower_dense",
    "opaque_false",
]

# Below this many samples the sparse Aδ lowering loses to the dense one (its chunk of flagged
# samples has a fixed cost): on olympic_rings the Aδ vjp at 120x80 takes 3.4 ms sparse against
# 2.8 ms dense, at 240x160 about 3 ms against 9 ms.
SPARSE_MIN_SAMPLES = 2**14


@lru_cache(maxsize=64)
def lower(graph: Graph, shape: tuple[int, ...], tile_samples: int | None = None):
    """A jitted `fn(params, inputs, seed) -> (fields, sums)` for `graph` over `shape` samples.

    `params` maps each parameter name to an array of its components, `inputs` each INPUT name
    to a field over the grid (array layout), `seed` is the RANDOM seed. `fields` is one array
    (field outputs, *grid array shape) and `sums` one vector (the summed outputs, added up over
    the grid padded by graph.record.sums.pad); either is None when the graph has none.

    A summed Aδ graph with a flip-free record gets the sparse lowering (`sparse.lower_sparse`);
    every other graph, and the parts of the sparse one, the dense tiled lowering (`lower_dense`).
    """
    check_supported(graph, SUPPORTED, "jax")
    field_ids, _, pad = output_roles(graph)
    record = flip_free_of(graph)
    large = math.prod(shape) >= SPARSE_MIN_SAMPLES
    if record is not None and large and not field_ids and not any(pad):
        return sparse.lower_sparse(graph, tuple(shape), record, tile_samples)
    return lower_dense(graph, tuple(shape), tile_samples)


def evaluate(
    graph: Graph,
    shape: tuple[int, ...],
    params: dict[str, np.ndarray],
    inputs: dict[str, np.ndarray] | None = None,
    *,
    seed: int = 0,
    check: bool = False,
    dtype=None,
    tile_samples: int | None = None,
) -> Evaluation:
    """Run the lowered function and return NumPy arrays (`numpy_ref.evaluate`'s contract).
    JAX runs float32 only: any other `dtype` is refused."""
    if dtype is not None and np.dtype(dtype) != np.float32:
        raise DiraxError("the jax backend runs float32; use backend='numpy' for float64")
    fn = lower(graph, tuple(shape), tile_samples)
    fields, sums = fn(params, inputs or {}, np.uint32(check_seed(seed)))
    fields = list(np.asarray(fields)) if fields is not None else []
    sums = list(np.asarray(sums, dtype=np.float64)) if sums is not None else []
    if check and not all(np.isfinite(a).all() for a in [*fields, *sums]):
        # locate the node with the reference interpreter; it raises NonFiniteError
        numpy_ref.evaluate(graph, shape, params, inputs, seed=seed, dtype=np.float32, check=True)
    warn_if_nonfinite(graph, fields, sums)
    return Evaluation(fields, sums)
