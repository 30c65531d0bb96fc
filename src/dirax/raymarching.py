"""Reports on a program's ray-marching loops (`dx.raymarch`), on top of the pipeline.

`invalid_pixels` finds the samples where a march was invalid: the SDF was NaN somewhere along
the ray, or the ray's direction had length 0. Those samples render as misses and get a zero
gradient (never a NaN in a parameter gradient); this function is how they are reported.
`loop_params` names the parameters a program's loops depend on (no random variables for them,
dissertation §3.3.1).
"""

from __future__ import annotations

import numpy as np

from dirax.analysis import analyze
from dirax.backends import numpy_ref
from dirax.dsl.params import resolve
from dirax.ir.graph import Graph
from dirax.ir.regions import march_loops


def invalid_pixels(program, width: int, height: int, params=None) -> np.ndarray:
    """An (H, W) bool image: True where one of the program's ray-marching loops was invalid."""
    graph = program.graph
    loops = march_loops(graph)
    if not loops:
        return np.zeros((height, width), dtype=bool)
    probe = Graph(
        f"{graph.name}.invalid", tuple(x.invalid for x in loops), graph.axes, graph.params
    )
    values = resolve(program.params, params, program.name)
    fields = numpy_ref.evaluate(probe, (width, height), values).fields
    return np.any(np.stack(fields) > 0.5, axis=0)


def loop_params(graph: Graph) -> frozenset[str]:
    """Names of the parameters that some ray-marching loop of `graph` depends on: those that
    move its surface (the SDF at the final position) or its rays."""
    loops = march_loops(graph)
    if not loops:
        return frozenset()
    roots = tuple(n for loop in loops for n in (loop.f0, loop.t))
    probe = Graph(graph.name, roots, graph.axes, graph.params)
    dep = analyze(probe)
    return frozenset(name for n in roots for name, _ in dep.params[n.id])
