"""Pareto dominance over (error, time), both minimised: ranks and frontiers.

Part of `dirax.tune`; used by the search (`genetic.py`: tournament and elitism by rank) and by
the reports. Pure functions of lists of (error, time) pairs, no randomness. Only the *order*
of the values matters to dominance, so a rank is unchanged by any monotone rescaling of time.
"""

from __future__ import annotations

from collections.abc import Sequence

Point = tuple[float, float]


def dominates(a: Point, b: Point) -> bool:
    """a is no worse than b in both objectives and better in at least one."""
    return a[0] <= b[0] and a[1] <= b[1] and (a[0] < b[0] or a[1] < b[1])


def pareto_ranks(points: Sequence[Point]) -> list[int]:
    """Non-dominated sorting: rank 0 for the non-dominated points, rank 1 for those that only
    rank-0 points dominate, and so on (Sitthi-Amorn et al.'s fitness, spec §4)."""
    n = len(points)
    beaten_by = [0] * n  # how many points dominate i
    beats: list[list[int]] = [[] for _ in range(n)]
    for i in range(n):
        for j in range(i + 1, n):
            if dominates(points[i], points[j]):
                beats[i].append(j)
                beaten_by[j] += 1
            elif dominates(points[j], points[i]):
                beats[j].append(i)
                beaten_by[i] += 1
    ranks = [0] * n
    layer = [i for i in range(n) if beaten_by[i] == 0]
    rank = 0
    while layer:
        following = []
        for i in layer:
            ranks[i] = rank
            for j in beats[i]:
                beaten_by[j] -= 1
                if beaten_by[j] == 0:
                    following.append(j)
        layer, rank = sorted(following), rank + 1
    return ranks


def non_dominated(points: Sequence[Point]) -> list[int]:
    """Indices of the points no other point dominates, by increasing time (then error).

    Points equal in both objectives are all kept (none dominates the others)."""
    keep = [i for i, p in enumerate(points) if not any(dominates(q, p) for q in points)]
    return sorted(keep, key=lambda i: (points[i][1], points[i][0], i))
