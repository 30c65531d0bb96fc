"""What every backend shares: the check that it can lower every op of a graph."""

from __future__ import annotations

from collections import Counter

from dirax.errors import UnsupportedOpError
from dirax.ir.graph import Graph
from dirax.ir.ops import Op


def check_supported(graph: Graph, supported: frozenset[Op], backend: str) -> None:
    """Raise one UnsupportedOpError naming every op of `graph` the backend lacks (with counts)."""
    missing = Counter(n.op for n in graph.nodes if n.op not in supported)
    if not missing:
        return
    lines = []
    for op, count in sorted(missing.items(), key=lambda kv: kv[0].name):
        first = next(n for n in graph.nodes if n.op is op)
        where = f", first at {first.loc}" if first.loc else ""
        lines.append(f"  {op.name.lower()} ({count} node{'s' * (count > 1)}{where})")
    raise UnsupportedOpError(
        f"the {backend} backend cannot lower {len(missing)} op(s) used by {graph.name!r}:\n"
        + "\n".join(lines)
        + "\nUse another backend (e.g. backend='numpy') or rewrite those operations."
    )
