"""A program definition: a Python function, its sampling axes and its declared parameters.

`ProgramDef.graph` runs the function once with traced values (Python loops unroll here) and
returns the verified IR. Components named with `dx.eliminate_if_unused` that are in `removed`
trace as their fallback, so their nodes never reach the graph. Running the program (render,
gradients) is added on top of this class by `dirax.program`, so the DSL itself never imports
a backend.
"""

from __future__ import annotations

import os
import traceback
from functools import cached_property
from types import SimpleNamespace

from dirax.dsl.params import Param
from dirax.dsl.trace import Trace
from dirax.dsl.values import Expr, Vec, as_node, is_number
from dirax.errors import DiraxError, ParamError, TraceError
from dirax.ir.graph import Graph, GraphRecord, ParamSpec, Traced
from dirax.ir.node import GraphBuilder
from dirax.ir.ops import Op
from dirax.ir.verify import verify

_DIRAX_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
_SHADER_DIR = os.path.join(_DIRAX_DIR, "shaders")


def _is_user_frame(filename: str) -> bool:
    path = os.path.abspath(filename)
    return not path.startswith(_DIRAX_DIR + os.sep) or path.startswith(_SHADER_DIR + os.sep)


class ProgramDef:
    """What a `@dx.program` decorator records. Subclassed by `dirax.Program`."""

    def __init__(
        self,
        fn,
        params: dict[str, Param] | None,
        axes: tuple[str, ...],
        name: str,
        removed=frozenset(),
    ):
        if not callable(fn):
            raise TraceError(f"@dx.program decorates a function, got {type(fn).__name__}")
        axes = tuple(axes)
        if not axes or len(set(axes)) != len(axes) or not all(isinstance(a, str) for a in axes):
            raise TraceError(f"axes must be distinct names such as ('x', 'y'), got {axes!r}")
        specs = []
        for key, decl in (params or {}).items():
            if not isinstance(key, str) or not key.isidentifier():
                raise ParamError(f"parameter names must be identifiers, got {key!r}")
            if not isinstance(decl, Param):
                raise ParamError(f"parameter {key!r} must be declared with dx.param(...)")
            specs.append(decl.named(key))
        removed = frozenset(removed)
        if not all(isinstance(r, str) for r in removed):
            raise TraceError(f"removed components are named by strings, got {sorted(removed)!r}")
        self.fn = fn
        self.axes = axes
        self.name = name
        self.params: tuple[ParamSpec, ...] = tuple(specs)
        self.removed: frozenset[str] = removed
        self.__doc__ = fn.__doc__
        self.__wrapped__ = fn

    def __repr__(self) -> str:
        without = f" without={','.join(sorted(self.removed))}" if self.removed else ""
        return f"<dirax program {self.name} axes={self.axes} params={len(self.params)}{without}>"

    @property
    def defaults(self) -> dict[str, float | tuple[float, ...]]:
        return {p.name: (p.default if p.is_vector else p.default[0]) for p in self.params}

    @property
    def components(self) -> tuple[str, ...]:
        """Names of the removable components (`dx.eliminate_if_unused`), in trace order.

        Removed components are listed too: their names are recorded even though their nodes
        are not in the graph."""
        return self.graph.record.traced.components

    @cached_property
    def output_size(self) -> int:
        """0 for a scalar program, else the number of channels of its vector output."""
        return self.graph.record.traced.channels

    @cached_property
    def graph(self) -> Graph:
        """The traced, verified IR of this program (traced once, then cached)."""
        builder = GraphBuilder()
        trace = Trace(builder, self.axes, {p.name: p for p in self.params}, removed=self.removed)
        axis_values = [Expr(builder.leaf(Op.AXIS, i), trace) for i in range(len(self.axes))]
        values = {}
        for spec in self.params:
            comps = [Expr(builder.leaf(Op.PARAM, (spec.name, i)), trace) for i in range(spec.size)]
            if not spec.is_vector:
                values[spec.name] = comps[0]
            else:
                values[spec.name] = Vec(*comps) if spec.size <= 4 else tuple(comps)
        with trace:
            try:
                result = self.fn(*axis_values, SimpleNamespace(**values))
            except DiraxError:
                raise
            except Exception as error:
                raise self._user_failure(error) from error
        if isinstance(result, Vec):
            channels, items = len(result), result.items
        elif isinstance(result, Expr) or is_number(result):
            channels, items = 0, (result,)
        else:
            raise TraceError(
                f"program {self.name!r} returned {type(result).__name__}; return a number, a "
                "traced scalar or a dx.vec2/vec3/vec4"
            )
        outputs = tuple(as_node(v, trace) for v in items)
        unknown = sorted(self.removed - set(trace.components))
        if unknown:
            known = ", ".join(trace.components) or "none"
            raise ParamError(
                f"program {self.name!r} has no component {', '.join(map(repr, unknown))} to "
                f"remove; its components are: {known}"
            )
        names = ("value",) if channels == 0 else tuple(f"channel{i}" for i in range(channels))
        record = GraphRecord(
            traced=Traced(channels, tuple(trace.components)),
            loops=tuple(trace.loops),  # ray-marching loops over these nodes (ir.regions)
        )
        graph = Graph(self.name, outputs, self.axes, self.params, names, record=record)
        return verify(graph)

    def _user_failure(self, error: Exception) -> TraceError:
        frames = [
            f for f in traceback.extract_tb(error.__traceback__) if _is_user_frame(f.filename)
        ]
        where = (
            f" at {frames[-1].filename}:{frames[-1].lineno} ({frames[-1].line})" if frames else ""
        )
        return TraceError(
            f"program {self.name!r} failed while being traced{where}: "
            f"{type(error).__name__}: {error}"
        )
