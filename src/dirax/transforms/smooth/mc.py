"""The Monte Carlo rule (§2.3): connected MC-marked parts of the graph, sampled n times.

Part of `transforms.smooth`. Nodes marked "mc" are grouped into connected sub-graphs
(union-find over the edges between them). A group's inputs (sources outside it) are taken as
independent: a float input X ~ N(μ, σ²) is drawn as μ + σ N, N standard normal; a bool input
with probability p as U < p. Every node of the group is evaluated on each of the n draws
(the group's sample count is that of its last node, its root). A node's statistics are
(Eq. 5.19) μ = mean of f_i, σ² = mean of f_i² - μ² (no Bessel correction).

The draws are per-pixel deterministic: uniforms come from RANDOM leaves (the counter-based
hash `semantics.hash_uniform` of the sample index, a stream id and the render seed) on
streams from MC_STREAM_BASE up, and normals from two uniforms by Box-Muller. Marking the
whole program MC is Gaussian-jittered supersampling with n samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from dirax.ir.node import Node
from dirax.ir.ops import DType, Op
from dirax.transforms.smooth.context import SmoothContext, Stat

MC_STREAM_BASE = 2**24  # clear of the program's streams and of random_variables' (2**20 up)


def mc_groups(nodes, is_mc) -> dict[int, int]:
    """node id -> group id (the id of the group's last node in `nodes` order), MC nodes only."""
    parent: dict[int, int] = {}

    def find(i: int) -> int:
        root = i
        while parent[root] != root:
            root = parent[root]
        while parent[i] != root:  # path compression
            parent[i], i = root, parent[i]
        return root

    for n in nodes:
        if is_mc(n):
            parent[n.id] = n.id
            for s in n.src:
                if s.id in parent:
                    parent[find(s.id)] = find(n.id)
    last: dict[int, int] = {}
    for n in nodes:  # topological order: the last member seen is the group's root
        if n.id in parent:
            last[find(n.id)] = n.id
    return {i: last[find(i)] for i in parent}


@dataclass
class Sampler:
    """Per-sample values of the MC nodes, and the draws of each group's inputs."""

    ctx: SmoothContext
    next_stream: int = MC_STREAM_BASE
    values: dict[int, list[Node]] = field(default_factory=dict)  # node id -> one per sample
    draws: dict[tuple[int, int], list[Node]] = field(default_factory=dict)

    def _uniform(self) -> Node:
        node = self.ctx.b.leaf(Op.RANDOM, self.next_stream)
        self.next_stream += 1
        return node

    # N = sqrt(-2 log(1 - U1)) cos(2π U2)   (Box-Muller; 1 - U1 lies in (0, 1])
    def _normal(self) -> Node:
        c = self.ctx
        u1, u2 = self._uniform(), self._uniform()
        radius = c.f(Op.SQRT, c.mul(c.const(-2.0), c.f(Op.LOG, c.sub(c.const(1.0), u1))))
        return c.mul(radius, c.f(Op.COS, c.mul(c.const(2.0 * math.pi), u2)))

    def _draw(self, group: int, src: Node, stat: Stat, n: int) -> list[Node]:
        key = (group, src.id)
        if key not in self.draws:
            c = self.ctx
            if c.is_zero(stat.var):
                out = [c.crisp(stat)] * n
            elif stat.is_bool:
                out = [c.lt(self._uniform(), stat.mean) for _ in range(n)]
            else:
                sd = c.sqrt(stat.var)
                out = [c.add(stat.mean, c.mul(sd, self._normal())) for _ in range(n)]
            self.draws[key] = out
        return self.draws[key]

    def sample(self, node: Node, group: int, members: dict[int, int], n: int) -> Stat:
        """Evaluate `node` (in `group`, with n samples) on every draw; return its statistics."""
        c = self.ctx
        per_src = []
        for s in node.src:
            if members.get(s.id) == group:
                per_src.append(self.values[s.id])
            else:
                per_src.append(self._draw(group, s, c.stats[s.id], n))
        samples = [c.b.node(node.op, *[v[i] for v in per_src], arg=node.arg) for i in range(n)]
        self.values[node.id] = samples
        as_float = [c.as_float(v) if v.dtype is DType.BOOL else v for v in samples]
        total = as_float[0]
        for v in as_float[1:]:
            total = c.add(total, v)
        mean = c.mul(c.const(1.0 / n), total)
        if node.dtype is DType.BOOL:
            return c.bernoulli(mean)
        squares = c.sq(as_float[0])
        for v in as_float[1:]:
            squares = c.add(squares, c.sq(v))
        second = c.mul(c.const(1.0 / n), squares)
        return Stat(mean, c.nonneg(c.sub(second, c.sq(mean))))
