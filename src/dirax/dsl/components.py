"""Removable components: `dx.eliminate_if_unused(name, value, fallback)` (dissertation §3.4.1.1).

Part of the DSL, the first stage of the pipeline. A component is a named step of a program
that could be taken out, such as compositing one ring over the image so far: `value` is the
result with the component, `fallback` the result without it (usually what was accumulated
before the step). A normal trace returns `value`. A program traced with the component in its
`removed` set (`Program.without`) returns `fallback`, so nothing downstream reads the
component's nodes: outputs are traced back from the returned values, and the unreached nodes
are not in the graph. `dirax.optimize.prune` uses this after a fit to drop components that do
not change the result (rings pushed off-image or hidden behind another one).
"""

from __future__ import annotations

from dirax.dsl.trace import active_trace, trace_error
from dirax.dsl.values import Expr, Vec, is_number


def _kind(value) -> str:
    """A short description of a value's structure, for error messages."""
    if isinstance(value, Vec):
        return f"vec{len(value)}"
    if isinstance(value, tuple | list):
        return "(" + ", ".join(_kind(v) for v in value) + ("," if len(value) == 1 else "") + ")"
    if isinstance(value, Expr):
        return "traced condition" if value.is_bool else "scalar"
    if is_number(value):
        return "scalar"
    return type(value).__name__


def _same_structure(value, fallback) -> bool:
    """Both scalars (numbers or traced), vectors of one size, or tuples of matching parts."""
    if isinstance(value, tuple | list) or isinstance(fallback, tuple | list):
        return (
            isinstance(value, tuple | list)
            and isinstance(fallback, tuple | list)
            and len(value) == len(fallback)
            and all(_same_structure(v, f) for v, f in zip(value, fallback, strict=True))
        )
    if isinstance(value, Vec) or isinstance(fallback, Vec):
        return isinstance(value, Vec) and isinstance(fallback, Vec) and len(value) == len(fallback)
    scalars = all(isinstance(v, Expr) or is_number(v) for v in (value, fallback))
    if not scalars:
        return False
    if isinstance(value, Expr) and isinstance(fallback, Expr):
        return value.is_bool == fallback.is_bool
    return True


def eliminate_if_unused(name: str, value, fallback):
    """`value`, or `fallback` when the program is traced without the component `name`.

    `value` and `fallback` are numbers, traced scalars, dx vectors or tuples of those, with the
    same structure, e.g. `color, z = dx.eliminate_if_unused("ring3", (new_color, new_z),
    (color, z))`. Names are unique strings within a program; `Program.components` lists them
    and `Program.without(names)` removes some.
    """
    trace = active_trace("dx.eliminate_if_unused")
    if not isinstance(name, str) or not name:
        raise trace_error(
            f"dx.eliminate_if_unused needs a non-empty string name first, got {name!r}"
        )
    if name in trace.components:
        raise trace_error(
            f"the component name {name!r} is used twice; each dx.eliminate_if_unused call in "
            "a program needs its own name (e.g. f'ring{i}' inside a loop)"
        )
    if not _same_structure(value, fallback):
        raise trace_error(
            f"dx.eliminate_if_unused({name!r}, value, fallback): value is {_kind(value)} but "
            f"fallback is {_kind(fallback)}; give both the same structure (numbers, traced "
            "scalars, vectors of one size, or tuples of those)"
        )
    trace.components.append(name)
    return fallback if name in trace.removed else value
