"""The one compile path: trace -> verify -> transform -> verify, readable top to bottom.

Every entry point (render, vjp, jax_function, the CLI) gets its graph from `compile_graph`,
so there is one place to look when asking "what IR does this run?". `dump=True` (or a set of
pass names) prints the IR after each named pass to stderr; that is the one debug setting.
"""

from __future__ import annotations

import sys

from dirax.errors import GradientError
from dirax.ir.graph import Graph
from dirax.ir.printer import dump as dump_text
from dirax.ir.verify import verify
from dirax.transforms.ad import ad_transform
from dirax.transforms.adelta import adelta_transform
from dirax.transforms.smooth import smooth_transform

# transform name -> IR -> IR function; later transforms (smooth, trace) add entries
TRANSFORMS = {"ad": ad_transform, "adelta": adelta_transform, "smooth": smooth_transform}


def _maybe_dump(dump: bool | set[str], name: str, graph: Graph) -> None:
    if dump is True or (isinstance(dump, set | frozenset | list | tuple) and name in dump):
        print(f"--- IR after {name} ---\n{dump_text(graph)}", file=sys.stderr)


def compile_graph(program, transform: str | None = None, dump: bool | set[str] = False) -> Graph:
    """The graph that runs `program` (a ProgramDef) under `transform` (None: the forward pass)."""
    graph = program.graph  # trace (cached per program) + verify
    _maybe_dump(dump, "trace", graph)
    if transform is None:
        return graph
    if transform not in TRANSFORMS:
        raise GradientError(
            f"unknown transform {transform!r}; available: {', '.join(sorted(TRANSFORMS))}"
        )
    cache = program.__dict__.setdefault("_compiled", {})
    if transform not in cache:
        cache[transform] = verify(TRANSFORMS[transform](graph))
    out = cache[transform]
    _maybe_dump(dump, transform, out)
    return out
