"""Tracing state: the builder a program is being recorded into, and the user's source line.

The first stage of the pipeline. A `Trace` lives only while a program's Python function runs
(an explicit context, not global state); traced values carry it, and the few DSL functions
that take no traced argument (`dx.random`) find it through a context variable.
"""

from __future__ import annotations

import contextvars
import functools
import itertools
import linecache
import os
import sys
from dataclasses import dataclass, field
from types import FrameType

from dirax.errors import TraceError
from dirax.ir.graph import ParamSpec
from dirax.ir.node import GraphBuilder, SourceLoc

_DSL_DIR = os.path.dirname(os.path.abspath(__file__))
_ACTIVE: contextvars.ContextVar[Trace | None] = contextvars.ContextVar("dirax_trace", default=None)
# the outermost DSL built-in call running now ("" outside one), for SourceLoc.builtin
_BUILTIN: contextvars.ContextVar[str] = contextvars.ContextVar("dirax_builtin", default="")
_BUILTIN_CALLS = itertools.count()


@dataclass
class Trace:
    """Everything recorded while one program's function runs."""

    builder: GraphBuilder
    axes: tuple[str, ...]
    params: dict[str, ParamSpec]
    next_stream: int = 0
    removed: frozenset[str] = frozenset()  # components traced as their fallback (dsl.components)
    components: list[str] = field(default_factory=list)  # component names, in trace order
    loops: list = field(default_factory=list)  # ir.regions.MarchLoop records (dx.raymarch)

    def __enter__(self) -> Trace:
        self._token = _ACTIVE.set(self)
        return self

    def __exit__(self, *exc) -> None:
        _ACTIVE.reset(self._token)


def active_trace(what: str) -> Trace:
    trace = _ACTIVE.get()
    if trace is None:
        raise TraceError(
            f"{what} can only be used inside a dirax program (a function decorated with "
            "@dx.program) while it is being traced"
        )
    return trace


def user_location() -> SourceLoc | None:
    """The innermost stack frame outside dirax's DSL package: the user's (or a shader's) line."""
    frame: FrameType | None = sys._getframe(1)
    while (
        frame is not None and os.path.dirname(os.path.abspath(frame.f_code.co_filename)) == _DSL_DIR
    ):
        frame = frame.f_back
    if frame is None:
        return None
    file = frame.f_code.co_filename
    line = frame.f_lineno
    return SourceLoc(file, line, linecache.getline(file, line).strip(), _BUILTIN.get())


def builtin(fn):
    """Mark `fn` as a DSL built-in made of several nodes (smoothstep, normalize, ...): the
    nodes made while its outermost call runs name that call in `SourceLoc.builtin`, so a
    program trace can log its results only (spec ch. 6 §6.3.2 b)."""

    @functools.wraps(fn)
    def call(*args, **kwargs):
        if _BUILTIN.get():
            return fn(*args, **kwargs)
        token = _BUILTIN.set(f"{fn.__name__}#{next(_BUILTIN_CALLS)}")
        try:
            return fn(*args, **kwargs)
        finally:
            _BUILTIN.reset(token)

    return call


def trace_error(message: str) -> TraceError:
    """A TraceError that starts with the user's file and line."""
    loc = user_location()
    where = f"{loc.file}:{loc.line}: " if loc else ""
    code = f"\n    {loc.code}" if loc and loc.code else ""
    return TraceError(f"{where}{message}{code}")
