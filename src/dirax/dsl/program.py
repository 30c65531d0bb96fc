"""A program definition: a Python function, its sampling axes and its declared parameters.

`ProgramDef.traced` runs the function once with traced values (Python loops unroll here) and
returns the verified IR. Components named with `dx.eliminate_if_unused` that are in `removed`
trace as their fallback, so their nodes never reach the graph. The definition also records the
program's declared layout (`size`, the parameters' fit hints, `raymarch_params`). Running the
program (render, gradients) and deriving programs from it are added on top of this class by
`dirax.program`, so the DSL itself never imports a backend.
"""

from __future__ import annotations

import os
import traceback
from collections.abc import Mapping
from functools import cached_property
from numbers import Integral
from types import MappingProxyType, SimpleNamespace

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
DEFAULT_SIZE = (256, 256)  # the layout of programs that declare no size=


def checked_size(size, program: str) -> tuple[int, int]:
    """A declared layout size: (width, height) in positive integers."""
    ok = isinstance(size, tuple | list) and len(size) == 2
    if not ok or not all(
        isinstance(v, Integral) and not isinstance(v, bool) and int(v) > 0 for v in size
    ):
        raise ParamError(f"program {program!r}: size is (width, height) in pixels, got {size!r}")
    return (int(size[0]), int(size[1]))


def _is_user_frame(filename: str) -> bool:
    path = os.path.abspath(filename)
    return not path.startswith(_DIRAX_DIR + os.sep) or path.startswith(_SHADER_DIR + os.sep)


class ProgramDef:
    """What a `@dx.program` decorator records. Subclassed by `dirax.Program`.

    Besides the function, its axes and parameters, a program declares its layout: `size`, the
    (width, height) its defaults are laid out for (read as `default_size`), the fit hints of
    its parameters (`init_ranges`, `param_scales`, from `dx.param(init=, scale=)`) and
    `raymarch_params`, the parameters a ray-marching loop depends on (random variables never
    perturb them). `smooth_rules` are the smoothing rules it states for its own nodes.
    """

    smooth_rules: Mapping[int, str] = MappingProxyType({})  # node id -> rule (`dx.smooth`)

    def __init__(
        self,
        fn,
        params: dict[str, Param] | None,
        axes: tuple[str, ...],
        name: str,
        removed=frozenset(),
        *,
        size=None,
        raymarch_params=(),
    ):
        if not callable(fn):
            raise TraceError(f"@dx.program decorates a function, got {type(fn).__name__}")
        axes = tuple(axes)
        if not axes or len(set(axes)) != len(axes) or not all(isinstance(a, str) for a in axes):
            raise TraceError(f"axes must be distinct names such as ('x', 'y'), got {axes!r}")
        declarations = dict(params or {})
        for key, decl in declarations.items():
            if not isinstance(key, str) or not key.isidentifier():
                raise ParamError(f"parameter names must be identifiers, got {key!r}")
            if not isinstance(decl, Param):
                raise ParamError(f"parameter {key!r} must be declared with dx.param(...)")
        removed = frozenset(removed)
        if not all(isinstance(r, str) for r in removed):
            raise TraceError(f"removed components are named by strings, got {sorted(removed)!r}")
        self.fn = fn
        self.axes = axes
        self.name = name
        self.declarations: dict[str, Param] = declarations
        self.params: tuple[ParamSpec, ...] = tuple(d.named(k) for k, d in declarations.items())
        self.removed: frozenset[str] = removed
        self.size = None if size is None else checked_size(size, name)
        self.raymarch_params: tuple[str, ...] = self._declared_names(raymarch_params)
        self.__doc__ = fn.__doc__
        self.__wrapped__ = fn

    def _declared_names(self, names) -> tuple[str, ...]:
        names = (names,) if isinstance(names, str) else tuple(names)
        unknown = [n for n in names if n not in self.declarations]
        if unknown:
            raise ParamError(f"program {self.name!r} declares no parameter {unknown}")
        return names

    @property
    def default_size(self) -> tuple[int, int]:
        """The (width, height) the defaults are laid out for: the declared `size`, else
        `DEFAULT_SIZE`."""
        return self.size if self.size is not None else DEFAULT_SIZE

    @default_size.setter
    def default_size(self, size) -> None:
        self.size = checked_size(size, self.name)

    @property
    def init_ranges(self) -> dict:
        """name -> (lo, hi) where random starts are drawn, for the parameters declaring one."""
        return {k: d.init for k, d in self.declarations.items() if d.init is not None}

    @property
    def param_scales(self) -> dict[str, float]:
        """name -> natural scale, for the parameters declaring one (`dx.param(scale=)`)."""
        return {k: d.scale for k, d in self.declarations.items() if d.scale is not None}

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
        return self._traced_record().components

    @cached_property
    def output_size(self) -> int:
        """0 for a scalar program, else the number of channels of its vector output."""
        return self._traced_record().channels

    def _traced_record(self) -> Traced:
        traced = self.graph.record.traced
        assert traced is not None, "tracing records Traced and every pass on a program keeps it"
        return traced

    @property
    def graph(self) -> Graph:
        """The program's IR: its trace (`dirax.Program` adds the passes it was derived by)."""
        return self.traced

    @cached_property
    def traced(self) -> Graph:
        """The traced, verified IR of the function (traced once, then cached)."""
        builder = GraphBuilder()
        trace = Trace(builder, self.axes, {p.name: p for p in self.params}, removed=self.removed)
        axis_values = [Expr(builder.leaf(Op.AXIS, i), trace) for i in range(len(self.axes))]
        values: dict[str, Expr | Vec | tuple[Expr, ...]] = {}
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
