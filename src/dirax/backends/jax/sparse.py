"""The sparse JAX lowering of an Aδ gradient graph: the full graph only where a jump is sampled.

A graph with a flip-free record (`ir.flip_free`) equals its cheap AD twin wherever no routed
condition flips along a half kernel, and edges are sparse. So one call:

1. evaluates the record's `masked` graph over the grid with the dense tiled lowering
   (`jax.dense.lower_dense`): the AD densities summed where no flip is seen, and the flag
   field saying where one is;
2. runs the full graph, made pointwise (`backends.pointwise`), on the flagged samples in
   chunks of CHUNK (a `while_loop` with as many trips as the flags need, so the work follows
   the number of edge samples). A chunk finds its samples by rank with a two-level search:
   the flags are packed as bits of 32-bit words, a binary search over the running count of
   set bits per word finds the word, and five popcount halvings find the bit (much faster
   than `jnp.nonzero` or a scan over blocks, whose cumsum XLA runs as a window sum);
3. returns the two sums added.

The values are the full graph's up to float rounding (the order of additions; and where the
AD densities stand in for it, AD's formulas, ~1e-7 relative in float32); the NumPy reference
(the definition) evaluates the full graph everywhere. Under `jax.vmap` (batched restarts) the
loop runs as many chunks as the member with the most flagged samples needs.

Random variables (§3.3) jitter the geometry per sample, so early in a fit many samples are
flagged, and each costs more than in the dense lowering (its random draws are recomputed at
every neighbour). Falling back to the dense lowering when many samples are flagged was tried
and made the demo fit slower to run and to compile, so every step takes this path. The
measurements behind these choices are in benchmarks/RESULTS.md ("moved from the docstrings").
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import jax
import jax.numpy as jnp

from dirax.backends.common import read_leaf, run_graph
from dirax.backends.jax.dense import lower_dense
from dirax.backends.jax.lowering import LOWERING, barrier, barriers_for, opaque_false
from dirax.backends.pointwise import leaf_shift, pointwise_graph
from dirax.ir.graph import Graph
from dirax.ir.node import Node
from dirax.ir.ops import DType, Op
from dirax.ir.semantics import hash_uniform

# Flagged samples per chunk: large enough that XLA's per-op overhead (the fusion barriers are
# conditionals) is amortised, small enough that a sparse edge set costs little more than itself.
CHUNK = 4096
WORD = 32  # flags per packed word (uint32: JAX keeps 64-bit integers off by default)


def lower_sparse(graph: Graph, shape: tuple[int, ...], record, tile_samples=None):
    """A jitted fn with `jax.lower`'s contract (no field outputs: returns None, sums)."""
    masked = lower_dense(record.masked, shape, tile_samples)
    full = pointwise_graph(graph)
    k = len(shape)
    array_shape = tuple(reversed(shape))
    halo = _input_halo(full, k)
    n_out = len(graph.outputs)

    def fn(params, inputs, seed):
        params = {name: jnp.asarray(v, dtype=jnp.float32).reshape(-1) for name, v in params.items()}
        seed = jnp.asarray(seed, dtype=jnp.uint32)
        flags, sums = masked(params, inputs, seed)
        words, counts, ends = _flag_words(flags[0].reshape(-1) > 0.0)
        count = ends[-1]
        widths = [(h, h) for h in reversed(halo)]
        padded = {
            name: jnp.pad(jnp.asarray(v, dtype=jnp.float32), widths) for name, v in inputs.items()
        }

        def chunk_sums(start):
            ranks = start + jnp.arange(CHUNK, dtype=jnp.int32)
            valid = ranks < count
            flat = jnp.where(valid, _ranked(words, counts, ends, ranks), 0)
            # stored once: XLA would otherwise fuse the search into every reader of the indices
            flat = barrier(flat, opaque_false())
            index = jnp.unravel_index(flat, array_shape)  # array dims: the last axis first
            per_axis = [index[k - 1 - a] for a in range(k)]
            outs = sample_values(full, per_axis, halo, params, padded, seed)
            return jnp.stack([jnp.sum(jnp.where(valid, o, 0.0)) for o in outs])

        def body(state):
            start, total = state
            return start + CHUNK, total + chunk_sums(start)

        _, extra = jax.lax.while_loop(
            lambda state: state[0] < count, body, (jnp.int32(0), jnp.zeros(n_out, jnp.float32))
        )
        return None, sums + extra

    return jax.jit(fn)


def _flag_words(flagged):
    """The flat flags packed as the bits of uint32 words (bit i of word w is sample 32 w + i;
    zero-padded), the set bits per word and their running total."""
    padded = jnp.concatenate([flagged, jnp.zeros((-flagged.shape[0]) % WORD, bool)])
    bits = padded.reshape(-1, WORD).astype(jnp.uint32) << jnp.arange(WORD, dtype=jnp.uint32)
    words = jnp.sum(bits, axis=1, dtype=jnp.uint32)  # distinct bits: the sum is the OR
    counts = jax.lax.population_count(words).astype(jnp.int32)
    return words, counts, jnp.cumsum(counts)


def _ranked(words, counts, ends, ranks):
    """Flat indices of the flagged samples of the given ranks (0-based, in index order)."""
    w = jnp.minimum(jnp.searchsorted(ends, ranks, side="right"), ends.shape[0] - 1)
    k = ranks - (ends[w] - counts[w])  # the k-th set bit of word w (0-based)
    word, bit = words[w], jnp.zeros_like(ranks)
    for width in (16, 8, 4, 2, 1):  # the bit lies in [bit, bit + 2 width): which half?
        mask = jnp.uint32((1 << width) - 1)
        below = jax.lax.population_count((word >> bit.astype(jnp.uint32)) & mask).astype(jnp.int32)
        upper = k >= below
        k = jnp.where(upper, k - below, k)
        bit = jnp.where(upper, bit + width, bit)
    return w * WORD + bit


def _input_halo(graph: Graph, k: int) -> tuple[int, ...]:
    """Per axis, the largest offset at which the pointwise graph reads an input."""
    halo = [0] * k
    for node in graph.nodes:
        if node.op is Op.NEIGHBOR:
            _, offsets = leaf_shift(node)
            for axis, offset in offsets.items():
                halo[axis] = max(halo[axis], abs(offset))
    return tuple(halo)


@dataclass(frozen=True)
class SampleLeaves:
    """The sparse leaf reader (`common.LeafReader`): the samples listed by `per_axis` (1-D
    index arrays, one per axis), each moved by `offsets` (axis -> offset). `padded` inputs are
    zero-padded by `halo` per axis, as the dense lowering pads them. A pointwise graph has
    NEIGHBOR only on leaves, so NEIGHBOR reads its leaf at the shifted samples."""

    per_axis: list
    halo: tuple[int, ...]
    params: dict
    padded: dict
    seed: object
    offsets: dict[int, int]

    def _shifted(self):
        return [self.per_axis[a] + self.offsets.get(a, 0) for a in range(len(self.per_axis))]

    def const(self, value, dtype: DType):
        return jnp.asarray(value, jnp.bool_ if dtype is DType.BOOL else jnp.float32)

    def axis(self, axis: int):
        return self._shifted()[axis].astype(jnp.float32) + 0.5

    def param(self, name: str, index: int):
        return self.params[name][index]

    def input(self, name: str):  # zero outside the grid, as the dense lowering pads it
        shifted = self._shifted()
        at = tuple(shifted[a] + self.halo[a] for a in reversed(range(len(shifted))))
        return self.padded[name][at]

    def random(self, stream: int):
        indices = [jax.lax.bitcast_convert_type(s, jnp.uint32) for s in self._shifted()]
        return hash_uniform(jnp, indices, stream, self.seed)

    def neighbor(self, node: Node, values):
        base, offsets = leaf_shift(node)
        return read_leaf(replace(self, offsets=offsets), base)


def sample_values(graph: Graph, per_axis, halo, params, padded, seed):
    """The outputs of a pointwise graph at the listed samples (1-D index arrays per axis)."""
    reader = SampleLeaves(per_axis, halo, params, padded, seed, offsets={})
    # as the dense lowering: shared costly values stored once
    values = run_graph(graph, reader, LOWERING, barriers_for(graph))
    n = per_axis[0].shape[0]
    return [jnp.broadcast_to(values[o.id], (n,)).astype(jnp.float32) for o in graph.outputs]
