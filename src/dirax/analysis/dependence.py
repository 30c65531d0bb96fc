"""Static analyses over a graph: what each node depends on, and where jumps come from.

Sits between the IR and the transforms: Aδ uses continuity and axis dependence to pick a rule
per node, the backends use the stencil radius to size the halo of a tile, and `dirax info`
prints the Dirac parameters. Every analysis is one forward sweep over `graph.nodes`.
"""

from __future__ import annotations

from dataclasses import dataclass

from dirax.ir.graph import Graph
from dirax.ir.ops import DISCONTINUOUS, JUMP_SOURCES, Op

ParamComponent = tuple[str, int]


@dataclass(frozen=True)
class Dependence:
    """Per node id: the sampling axes and the parameter components it depends on."""

    axes: dict[int, frozenset[int]]
    params: dict[int, frozenset[ParamComponent]]
    discontinuous: dict[int, bool]  # True iff a DISCONTINUOUS op lies among its inputs (or itself)


def analyze(graph: Graph) -> Dependence:
    all_axes = frozenset(range(len(graph.axes)))
    axes: dict[int, frozenset[int]] = {}
    params: dict[int, frozenset[ParamComponent]] = {}
    disc: dict[int, bool] = {}
    empty: frozenset = frozenset()
    for node in graph.nodes:
        if node.op is Op.AXIS:
            axes[node.id] = frozenset({node.arg})
        elif node.op in (Op.RANDOM, Op.INPUT):
            axes[node.id] = all_axes  # varies from sample to sample
        else:
            axes[node.id] = empty.union(*(axes[s.id] for s in node.src))
        if node.op is Op.PARAM:
            params[node.id] = frozenset({node.arg})
        else:
            params[node.id] = empty.union(*(params[s.id] for s in node.src))
        disc[node.id] = node.op in DISCONTINUOUS or any(disc[s.id] for s in node.src)
    return Dependence(axes, params, disc)


def dirac_params(graph: Graph, dep: Dependence | None = None) -> frozenset[ParamComponent]:
    """Parameter components that the argument of some jump depends on (min/max/abs excluded)."""
    dep = dep or analyze(graph)
    found: set[ParamComponent] = set()
    for node in graph.nodes:
        if node.op in JUMP_SOURCES:
            for s in node.src:
                found |= dep.params[s.id]
    return frozenset(found)


def stencil_radius(graph: Graph) -> tuple[int, ...]:
    """Per axis, how many samples away an output may read (nested NEIGHBOR offsets add up)."""
    k = len(graph.axes)
    radius: dict[int, tuple[int, ...]] = {}
    zero = (0,) * k
    for node in graph.nodes:
        r = zero
        for s in node.src:
            r = tuple(max(a, b) for a, b in zip(r, radius[s.id], strict=True))
        if node.op is Op.NEIGHBOR:
            axis, offset = node.arg
            r = tuple(v + abs(offset) if i == axis else v for i, v in enumerate(r))
        radius[node.id] = r
    out = zero
    for o in graph.outputs:
        out = tuple(max(a, b) for a, b in zip(out, radius[o.id], strict=True))
    return out
