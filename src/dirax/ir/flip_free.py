"""A gradient graph's flip-free twin: a cheaper graph with the same values wherever no jump is
sampled. A record in `graph.record.flip_free`, given to the Aδ graph when the Aδ transform
builds it, read by the JAX backend (`backends.jax.sparse`).

The Aδ graph (ch. 2) differs from plain AD only through its jump terms, and every jump term is
gated by a select condition that flips between a sample and a neighbour of its kernels. When no
other rule read a neighbour (no averaged product, no secant, no ray-marching loop), then at a
sample where no routed condition flips along any half kernel:

- every jump weight is an exact 0 and the flip count is 0, so no half kernel is nullified;
- the two half kernels of each axis compute the same AD values, and their average ½(g + g) is
  g exactly; the axis choice keeps axis 0, which holds the same g.

So there the Aδ density is the AD density: the same math, though the two rule tables round
differently (adj * (0.5 / out) against (adj * 0.5) / out), so in float32 they agree to about
1e-7 relative. Edges are sparse (about 2% of the pixels of the 10-ring logo), so a backend may
sum the AD densities (~20x fewer nodes) where no flip is seen and evaluate the full graph only
at the flagged samples. The record's `masked` graph gives the first part and the flags: its
outputs are, per summed output of the graph, the AD density where no flip is seen and 0 where
one is (summed), then the flag field, 1.0 where one is. The flags compare the routed
conditions packed as bits of float codes, one neighbour read per code and half kernel
(`adelta.transform._flagged`). The NumPy reference never uses the record (it is the
definition): the record changes speed, and sums only by float rounding.

A program that reads neighbours itself (NEIGHBOR in its own graph) gets no record: the AD rule
of NEIGHBOR moves an adjoint to another sample, which need not be flagged.

The record describes the sums of exactly the graph it was built with: a pass that derives a
graph from an Aδ graph (a gradient map, an extra output) builds the new graph without it.
"""

from __future__ import annotations

from dataclasses import dataclass

from dirax.ir.graph import Graph


@dataclass(frozen=True, eq=False)
class FlipFree:
    """See the module docstring; `masked` has the graph's parameters and inputs."""

    masked: Graph  # n summed AD densities (zero where flagged), then the flag field


def flip_free_of(graph: Graph) -> FlipFree | None:
    """The graph's flip-free record, if it has one."""
    return graph.record.flip_free
