"""The compile path: named passes, options, and a cache whose counters show what was rebuilt.

Reuse is checked through `CompileCache.runs` (how often each pass ran and how often a backend
lowered a graph), never by timing.
"""

from __future__ import annotations

import gc
import warnings

import numpy as np
import pytest

import dirax as dx
from dirax import compile as pipeline
from dirax.compile import (
    ALL_FIELDS,
    CACHE,
    PASSES,
    PIPELINE,
    TRANSFORMS,
    CompileCache,
    CompileOptions,
    compile_graph,
    transform_graph,
)
from dirax.errors import GradientError
from dirax.ir.verify import verify
from dirax.transforms.adelta import AdeltaOptions
from dirax.transforms.offset import OFFSET_PARAM
from dirax.transforms.smooth import SmoothingFallbackWarning

W, H = 12, 8


def make_disc():
    """A fresh program per test, so the cache's counters start from nothing for it."""

    @dx.program(params={"cx": dx.param(6.0, 0, 12), "r": dx.param(3.0, 0.5, 6)})
    def disc(x, y, p):
        inside = (x - p.cx) ** 2 + (y - 4.0) ** 2 < p.r * p.r
        return dx.select(inside, 1.0, 0.0)

    return disc


class Runs:
    """Counts of the default cache since the start of a test."""

    def __init__(self):
        self.start = dict(CACHE.runs)

    def __getitem__(self, kind: str) -> int:
        return CACHE.runs[kind] - self.start.get(kind, 0)


def test_every_pass_name_is_a_stage_compile_graph_stops_after():
    disc = make_disc()
    assert PASSES[0] == "trace" and set(TRANSFORMS) <= set(PASSES)
    assert [p.name for p in PIPELINE] == ["offset", "transform", "fields"]
    assert compile_graph(disc, "trace") is disc.graph
    assert compile_graph(disc) is disc.graph
    for name in PASSES:
        verify(compile_graph(disc, name))
    assert OFFSET_PARAM in [p.name for p in compile_graph(disc, "offset").params]
    assert "_compiled" not in disc.__dict__  # no private dict on the program


def test_unknown_pass_or_transform_is_a_clear_error():
    with pytest.raises(GradientError, match="unknown transform 'magic'.*adelta"):
        compile_graph(make_disc(), "magic")
    with pytest.raises(GradientError, match="unknown transform"):
        CompileOptions(transform="magic")
    with pytest.raises(dx.DiraxError, match="unknown backend"):
        CompileOptions(backend="cuda")


def test_a_graph_is_built_once_per_program_and_options():
    disc, runs = make_disc(), Runs()
    first = compile_graph(disc, "adelta")
    assert compile_graph(disc, "adelta") is first
    assert compile_graph(disc, options=CompileOptions(transform="adelta")) is first
    assert runs["adelta"] == 1 and runs["trace"] == 1
    other = compile_graph(disc, options=CompileOptions("adelta", AdeltaOptions(axes=(0,))))
    assert other is not first and runs["adelta"] == 2
    again = compile_graph(disc, options=CompileOptions("adelta", AdeltaOptions(axes=(0,))))
    assert again is other and runs["adelta"] == 2  # equal options, a new instance: same key
    # the fields pass reuses the cached transform
    fields = compile_graph(disc, options=CompileOptions("adelta", fields=ALL_FIELDS))
    assert runs["adelta"] == 2 and runs["fields"] == 1
    assert len(fields.outputs) == len(first.outputs) and fields.record.sums is None


def test_programs_do_not_share_entries_and_leave_the_cache_when_collected():
    cache = CompileCache()
    a, b = make_disc(), make_disc()
    ga = compile_graph(a, "ad", cache=cache)
    gb = compile_graph(b, "ad", cache=cache)
    assert ga is not gb and cache.runs["ad"] == 2
    assert len(cache) == 2
    del a, ga
    gc.collect()
    assert len(cache) == 1


def test_the_cache_keeps_a_bounded_number_of_entries_per_program():
    cache = CompileCache(per_program=3)
    disc = make_disc()
    for axes in ((0,), (1,), (0, 1), (0,)):
        compile_graph(disc, options=CompileOptions("adelta", AdeltaOptions(axes=axes)), cache=cache)
    assert cache.runs["adelta"] == 4  # (0,) was evicted by the time it came back


def test_dump_prints_the_ir_after_each_pass_that_ran(capsys):
    disc = make_disc()
    compile_graph(disc, "adelta")  # cached: the dump still shows every stage
    compile_graph(disc, options=CompileOptions("adelta", fields=(0,)), dump=True)
    err = capsys.readouterr().err
    assert [line for line in err.splitlines() if line.startswith("--- IR after")] == [
        "--- IR after trace ---",
        "--- IR after adelta ---",
        "--- IR after fields ---",
    ]
    compile_graph(disc, "ad", dump={"ad"})
    assert capsys.readouterr().err.startswith("--- IR after ad ---")


def test_transform_graph_runs_the_passes_on_a_given_graph_uncached():
    disc, runs = make_disc(), Runs()
    options = CompileOptions(transform="smooth")
    a = transform_graph(disc.graph, options)
    b = transform_graph(disc.graph, options)
    assert a is not b and runs["smooth"] == 2
    assert [n.op for n in a.nodes] == [n.op for n in compile_graph(disc, "smooth").nodes]


def test_a_second_gradient_map_with_new_values_lowers_nothing():
    disc, runs = make_disc(), Runs()
    first = disc.gradient_map({"r": 3.0}, "r", W, H)
    assert runs["lower"] == 1 and runs["adelta"] == 1 and runs["fields"] == 1
    second = disc.gradient_map({"r": 2.5, "cx": 5.0}, "r", W, H)
    assert (runs["lower"], runs["adelta"], runs["fields"], runs["trace"]) == (1, 1, 1, 1)
    assert not np.array_equal(first, second)  # new values did run
    want = disc.gradient_map({"r": 2.5, "cx": 5.0}, "r", W, H, backend="numpy")
    np.testing.assert_allclose(second, want, atol=1e-5)
    disc.gradient_map({"r": 2.5}, "cx", W, H)  # another parameter: its own fields graph
    assert runs["fields"] == 2 and runs["lower"] == 2 and runs["adelta"] == 1


def test_vjp_render_and_jax_function_reuse_their_lowered_functions():
    disc, runs = make_disc(), Runs()
    cot = np.ones((H, W), np.float32)
    disc.vjp({"r": 3.0}, cot, method="adelta")
    disc.vjp({"r": 2.0}, cot, method="adelta")
    assert runs["adelta"] == 1 and runs["lower"] == 1
    disc.render(W, H, {"r": 3.0})
    disc.render(W, H, {"r": 2.0})
    assert runs["lower"] == 2
    f = dx.jax_function(disc, W, H, method="adelta")
    g = dx.jax_function(disc, W, H, method="adelta")
    assert runs["lower"] == 2 and runs["adelta"] == 1  # the render's and the vjp's functions
    np.testing.assert_array_equal(np.asarray(f({"r": 2.0})), np.asarray(g({"r": 2.0})))
    disc.render(W + 1, H)  # another grid: lowered again
    assert runs["lower"] == 3


def test_the_numpy_backend_is_not_lowered():
    disc, runs = make_disc(), Runs()
    disc.render(W, H, backend="numpy")
    assert runs["lower"] == 0 and runs["trace"] == 1


def test_lowering_needs_the_grid_size():
    with pytest.raises(dx.DiraxError, match="grid size"):
        pipeline.lower(make_disc(), CompileOptions())


def test_smoothing_warns_about_fallbacks_each_time_though_the_graph_is_cached():
    @dx.program()
    def angle(x, y, p):
        return dx.atan2(y - 4.0, x - 6.0)

    runs = Runs()
    for _ in range(2):
        with pytest.warns(SmoothingFallbackWarning, match="atan2"):
            smoothed = dx.smooth(angle)
    assert runs["smooth"] == 1
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        smoothed.render(W, H, backend="numpy")  # renders do not warn again
