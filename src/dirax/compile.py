"""The one compile path: trace -> passes -> verify -> lower, readable top to bottom.

Every entry point (render, vjp, gradient_map, jax_function, dx.smooth, the gradient-error
metric, the smoothing search, the CLI) gets its graph and its lowered function here, so there
is one place to look when asking "what IR does this run, and was it built again?".

`CompileOptions` says what to build; the pipeline is the list `PIPELINE` of named passes, each
followed by `verify`:

    trace                  the program's traced, verified IR (`dsl.program`)
    offset                 the grid shifted by the `__offset` parameter    (options.offsets)
    ad | adelta | smooth | trace_features
                           the transform `options.transform`, with its options
    fields                 chosen outputs returned per sample, not summed  (options.fields)

then `lower` asks the backend `options.backend` for a function over the grid `options.shape`.
`dump=True` (or a set of pass names) prints the IR after each pass to stderr; `PASSES` are the
names `compile_graph(program, name)` stops after (what `dirax info --dump-after` takes).

`CompileCache` keeps every intermediate graph and lowered function per program (by identity,
dropped with the program) and options, so a second render, vjp or gradient map with new
parameter values reuses them; its counters (`runs` per pass and for "lower", `hits`,
`misses`) show what was built again. `CACHE` is the one every entry point uses by default.
"""

from __future__ import annotations

import contextlib
import sys
import threading
import warnings
import weakref
from collections import Counter, OrderedDict
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, is_dataclass, replace
from dataclasses import fields as dataclass_fields

import numpy as np

from dirax.backends import BACKENDS, get_backend
from dirax.errors import DiraxError, GradientError
from dirax.ir.graph import Graph
from dirax.ir.printer import dump as dump_text
from dirax.ir.verify import verify
from dirax.transforms.ad import ad_transform
from dirax.transforms.adelta import AdeltaOptions, adelta_transform
from dirax.transforms.offset import with_axis_offsets
from dirax.transforms.reverse import field_outputs
from dirax.transforms.smooth import SmoothOptions, smooth_transform
from dirax.transforms.trace import TraceOptions, trace_features

# transform name -> IR -> IR function (with its options as second argument, for those named in
# TRANSFORM_OPTIONS)
TRANSFORMS: dict[str, Callable[..., Graph]] = {
    "ad": ad_transform,
    "adelta": adelta_transform,
    "smooth": smooth_transform,
    "trace_features": trace_features,  # ch. 6: every kept intermediate as an output
}
# transform name -> the CompileOptions field holding its options (passed as second argument)
TRANSFORM_OPTIONS = {"adelta": "adelta", "smooth": "smoothing", "trace_features": "trace_features"}
ALL_FIELDS = "all"  # options.fields: every output of the graph, per sample


@dataclass(frozen=True)
class CompileOptions:
    """What to build: which passes run, with which options, lowered for which backend and grid.

    `fields` None leaves the outputs as the transform made them; a tuple of output indices
    (negative ones count from the end) or ALL_FIELDS keeps those outputs as per-sample fields
    (a gradient map). `shape` (grid size in axis order) is needed by `lower` and `evaluate`.
    """

    transform: str | None = None
    adelta: AdeltaOptions = field(default_factory=AdeltaOptions)
    smoothing: SmoothOptions = field(default_factory=SmoothOptions)
    trace_features: TraceOptions = field(default_factory=TraceOptions)
    offsets: bool = False
    fields: tuple[int, ...] | str | None = None
    backend: str = "jax"
    shape: tuple[int, ...] | None = None

    def __post_init__(self):
        if self.transform is not None and self.transform not in TRANSFORMS:
            raise GradientError(
                f"unknown transform {self.transform!r}; available: {', '.join(sorted(TRANSFORMS))}"
            )
        if self.backend not in BACKENDS:
            get_backend(self.backend)  # raises the unknown-backend error
        if self.fields is not None and self.fields != ALL_FIELDS:
            object.__setattr__(self, "fields", tuple(int(i) for i in self.fields))
        if self.shape is not None:
            object.__setattr__(self, "shape", tuple(self.shape))


@dataclass(frozen=True)
class Pass:
    """One named step of the pipeline: graph -> graph, run when `applies(options)`."""

    name: str
    applies: Callable[[CompileOptions], bool]
    run: Callable[[Graph, CompileOptions], Graph]
    settings: Callable[[CompileOptions], object] = lambda options: ()  # part of the cache key


def _transform(graph: Graph, options: CompileOptions) -> Graph:
    name = options.transform
    assert name is not None, "the transform pass runs only when a transform is named"
    if name in TRANSFORM_OPTIONS:
        return TRANSFORMS[name](graph, getattr(options, TRANSFORM_OPTIONS[name]))
    return TRANSFORMS[name](graph)


def _transform_settings(options: CompileOptions) -> object:
    name = options.transform
    return freeze(getattr(options, TRANSFORM_OPTIONS[name])) if name in TRANSFORM_OPTIONS else ()


def _fields(graph: Graph, options: CompileOptions) -> Graph:
    if options.fields == ALL_FIELDS:
        return field_outputs(graph)
    assert isinstance(options.fields, tuple), "the fields pass runs only when fields are chosen"
    return field_outputs(graph, [i % len(graph.outputs) for i in options.fields])


PIPELINE: tuple[Pass, ...] = (
    Pass("offset", lambda o: o.offsets, lambda graph, o: with_axis_offsets(graph)),
    Pass("transform", lambda o: o.transform is not None, _transform, _transform_settings),
    Pass("fields", lambda o: o.fields is not None, _fields, lambda o: o.fields),
)
# the stages `compile_graph(program, name)` stops after ("transform" runs under its own name)
PASSES = ("trace", "offset", *TRANSFORMS)


def freeze(value) -> object:
    """A hashable, comparable stand-in for options (dataclasses, mappings, arrays, lists)."""
    if is_dataclass(value) and not isinstance(value, type):
        return (
            type(value).__name__,
            tuple((f.name, freeze(getattr(value, f.name))) for f in dataclass_fields(value)),
        )
    if isinstance(value, Mapping):
        return ("map", tuple(sorted(((freeze(k), freeze(v)) for k, v in value.items()), key=repr)))
    if isinstance(value, np.ndarray):
        return ("array", value.shape, tuple(value.ravel().tolist()))
    if isinstance(value, list | tuple):
        return tuple(freeze(v) for v in value)
    return value


class CompileCache:
    """Graphs and lowered functions per program and options, with counters.

    Entries live while their program does (keyed by its identity, removed when it is garbage
    collected), at most `per_program` of them per program, least recently used first out.
    `runs[name]` counts how often each pass ran and how often a backend lowered a graph
    ("lower"); `hits` and `misses` count cache lookups.
    """

    def __init__(self, per_program: int = 128):
        self.per_program = per_program
        self.runs: Counter[str] = Counter()
        self.hits = 0
        self.misses = 0
        self._entries: dict[int, OrderedDict] = {}
        self._warning_registry: dict = {}  # warnings' "once per location" record
        self._building = threading.RLock()

    def get(self, program, key: tuple, kind: str, build, replay_warnings=False) -> object:
        """The entry `key` of `program`, built (and counted under `kind`) when missing.

        Warnings raised while building (a smoothing fallback) are kept with the entry;
        `replay_warnings` warns them again on a hit, for callers that warned on every call
        before their result was cached."""
        entries = self._entries.get(id(program))
        if entries is None:
            entries = self._entries[id(program)] = OrderedDict()
            # forget a program's entries when it goes (its id is reused afterwards); one
            # that cannot be weakly referenced keeps them until `clear`
            with contextlib.suppress(TypeError):
                weakref.finalize(program, self._entries.pop, id(program), None)
        if key in entries:
            self.hits += 1
            entries.move_to_end(key)
            value, caught = entries[key]
            if replay_warnings:
                self._warn(caught)
            return value
        self.misses += 1
        # one build at a time (the view server has threads): recording warnings swaps the
        # process-wide warning state
        with self._building, warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            value = self.build(kind, build)
        self._warn(caught)  # under the caller's filters: "error" raises before it is stored
        entries[key] = (value, tuple(caught))
        while len(entries) > self.per_program:
            entries.popitem(last=False)
        return value

    def _warn(self, caught) -> None:
        for w in caught:
            warnings.warn_explicit(
                w.message, w.category, w.filename, w.lineno, registry=self._warning_registry
            )

    def build(self, kind: str, build: Callable[[], object]) -> object:
        """Build something uncached, counted under `kind`."""
        self.runs[kind] += 1
        return build()

    def clear(self) -> None:
        self._entries.clear()

    def __len__(self) -> int:
        """How many programs have entries."""
        return len(self._entries)

    def stats(self) -> dict:
        return {"hits": self.hits, "misses": self.misses, "runs": dict(self.runs)}

    def __repr__(self) -> str:
        return f"CompileCache(hits={self.hits}, misses={self.misses}, runs={dict(self.runs)})"


CACHE = CompileCache()


def _maybe_dump(dump: bool | set[str], name: str, graph: Graph) -> None:
    if dump is True or (isinstance(dump, set | frozenset | list | tuple) and name in dump):
        print(f"--- IR after {name} ---\n{dump_text(graph)}", file=sys.stderr)


def options_for(stage: str | None, options: CompileOptions | None = None) -> CompileOptions:
    """`options` (default: the forward pass) extended to run up to the pass named `stage`."""
    options = CompileOptions() if options is None else options
    if stage is None or stage == "trace":
        return options
    if stage == "offset":
        return replace(options, offsets=True)
    if stage not in TRANSFORMS:
        raise GradientError(
            f"unknown transform {stage!r}; available: {', '.join(sorted(TRANSFORMS))} "
            f"(passes: {', '.join(PASSES)})"
        )
    return replace(options, transform=stage)


def _run_pipeline(graph: Graph, options: CompileOptions, dump, fetch) -> tuple[tuple, Graph]:
    """Run every pass that applies, verifying and dumping after each. `fetch(key, name,
    build)` returns the graph of the pipeline prefix `key` (cached or built); returns the
    last key and graph."""
    _maybe_dump(dump, "trace", graph)
    key: tuple = ("trace",)
    for step in PIPELINE:
        if not step.applies(options):
            continue
        name = step.name
        if step.name == "transform" and options.transform is not None:
            name = options.transform  # the transform pass runs under its own name
        key = (*key, (name, step.settings(options)))

        def build(step=step, source=graph):
            return verify(step.run(source, options))

        graph = fetch(key, name, build)
        _maybe_dump(dump, name, graph)
    return key, graph


def _compiled(program, options, dump, cache, replay_warnings=False) -> tuple[tuple, Graph]:
    traced = cache.get(program, ("trace",), "trace", lambda: program.graph)

    def fetch(key, name, build):
        return cache.get(program, key, name, build, replay_warnings)

    return _run_pipeline(traced, options, dump, fetch)


def compile_graph(
    program,
    transform: str | None = None,
    dump: bool | set[str] = False,
    *,
    options: CompileOptions | None = None,
    cache: CompileCache | None = None,
    replay_warnings: bool = False,
) -> Graph:
    """The graph that runs `program` (a ProgramDef): up to the pass `transform` (None or
    "trace": the forward pass; see PASSES), or as `options` say. Cached per program;
    `replay_warnings` warns a cached pass's warnings again (see `CompileCache.get`)."""
    options = options_for(transform, options)
    cache = CACHE if cache is None else cache
    return _compiled(program, options, dump, cache, replay_warnings)[1]


def transform_graph(
    graph: Graph, options: CompileOptions, dump=False, cache: CompileCache | None = None
) -> Graph:
    """The pipeline on a graph that is not a program's (a search's many variants): uncached,
    each pass counted in `cache.runs`."""
    cache = CACHE if cache is None else cache
    return _run_pipeline(graph, options, dump, lambda key, name, build: cache.build(name, build))[1]


def _checked_shape(options: CompileOptions) -> tuple[int, ...]:
    if options.shape is None:
        raise DiraxError("lowering needs the grid size: CompileOptions(shape=...)")
    return options.shape


def _backend_lower(backend: str, graph: Graph, shape: tuple[int, ...]):
    # three arguments: the same call, and so the same backend cache entry, as its `evaluate`
    return get_backend(backend).lower(graph, shape, None)


def lower_graph(graph: Graph, shape, backend: str = "jax", cache: CompileCache | None = None):
    """`backend`'s function `fn(params, inputs, seed) -> (fields, sums)` for `graph` over a
    grid of `shape` samples; uncached here (the backend keeps its own per-graph cache),
    counted as "lower"."""
    cache = CACHE if cache is None else cache
    return cache.build("lower", lambda: _backend_lower(backend, graph, tuple(shape)))


def lower(program, options: CompileOptions, *, cache: CompileCache | None = None):
    """The lowered function `fn(params, inputs, seed) -> (fields, sums)` of `program` under
    `options`, over the grid `options.shape`; built once per program, options and grid."""
    cache = CACHE if cache is None else cache
    shape = _checked_shape(options)
    key, graph = _compiled(program, options, False, cache)
    # the graph's identity too: a graph rebuilt after eviction is lowered for itself (the
    # old function holds the old graph, so its id cannot come back meanwhile)
    return cache.get(
        program,
        ("lower", key, id(graph), options.backend, shape),
        "lower",
        lambda: _backend_lower(options.backend, graph, shape),
    )


def evaluate(
    program,
    options: CompileOptions,
    params: dict[str, np.ndarray],
    inputs: dict[str, np.ndarray] | None = None,
    *,
    seed: int = 0,
    check: bool = False,
    dtype=None,
    cache: CompileCache | None = None,
):
    """Run `program` under `options` on its backend over `options.shape`: an Evaluation
    (fields, sums as NumPy arrays), in `dtype` where the backend runs it (the jax backend
    refuses all but float32)."""
    cache = CACHE if cache is None else cache
    shape = _checked_shape(options)
    graph = compile_graph(program, options=options, cache=cache)
    module = get_backend(options.backend)
    if hasattr(module, "lower"):  # built once per graph and grid; `evaluate` then reuses it
        lower(program, options, cache=cache)
    return module.evaluate(graph, shape, params, inputs, seed=seed, check=check, dtype=dtype)


_REGION_FUNCTIONS: OrderedDict = OrderedDict()  # (graph id, region shape) -> (graph, function)


def lower_region(graph: Graph, region_shape, cache: CompileCache | None = None):
    """A jitted `fn(params, origin, seed) -> (outputs, *array shape)` float32 array: every
    output of `graph` over a region of `region_shape` samples (axis order) whose first sample
    has grid index `origin` (an int32 vector, one per axis). AXIS and RANDOM read the global
    index, so blocks of a grid give the values the whole grid gives there (neighbour reads
    clamp at the region's edge: pad a block by the stencil radius). JAX backend; kept for the
    last 16 graphs and shapes, counted as "lower"."""
    key = (id(graph), tuple(region_shape))
    found = _REGION_FUNCTIONS.get(key)
    if found is not None and found[0] is graph:
        _REGION_FUNCTIONS.move_to_end(key)
        return found[1]
    cache = CACHE if cache is None else cache

    def build():
        from dirax.backends.jax.dense import lower_region as lower_jax_region

        return lower_jax_region(graph, region_shape)

    fn = cache.build("lower", build)
    _REGION_FUNCTIONS[key] = (graph, fn)
    while len(_REGION_FUNCTIONS) > 16:
        _REGION_FUNCTIONS.popitem(last=False)
    return fn
