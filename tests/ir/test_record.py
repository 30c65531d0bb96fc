"""The typed graph record (ir.graph.GraphRecord): no dict-typed meta is left, every record is
immutable, and each pass builds its output with the record that is true of it."""

from __future__ import annotations

import dataclasses
import functools

import pytest

import dirax as dx
from dirax.ir import Graph, GraphBuilder, Op
from dirax.ir.flip_free import FlipFree, flip_free_of
from dirax.ir.graph import GraphRecord, ParamComponent, Sums, Traced, sums_of
from dirax.ir.regions import MarchLoop, march_loops, without_loops
from dirax.transforms.ad import ad_transform
from dirax.transforms.adelta import AdeltaOptions, adelta_transform
from dirax.transforms.reverse import field_outputs


@dx.program(params={"c": dx.param((4.0, 4.0)), "r": dx.param(2.5)}, axes=("x", "y"))
def disk(x, y, p):
    return dx.select((x - p.c[0]) ** 2 + (y - p.c[1]) ** 2 < p.r * p.r, 1.0, 0.0)


@dx.program(params={"r": dx.param(0.7)})
def ball(x, y, p):
    o, d = dx.vec3((x - 4.0) * 0.25, (4.0 - y) * 0.25, -3.0), dx.vec3(0.0, 0.0, 1.0)
    hit = dx.raymarch(lambda q: dx.length(q) - p.r, o, d, steps=8)
    return dx.select(hit.hit, 1.0, 0.0)


@functools.cache
def _graphs() -> list[Graph]:
    adelta = adelta_transform(disk.graph)
    return [
        disk.graph,
        ball.graph,
        ad_transform(disk.graph),
        adelta,
        flip_free_of(adelta).masked,
        field_outputs(adelta),
        adelta_transform(disk.graph, AdeltaOptions(emit_axis_choice=True)),
        dx.compile_graph(ball, "smooth"),
    ]


# the smoothed loop's comparisons have no closed-form rule and fall back to Monte Carlo
pytestmark = pytest.mark.filterwarnings(
    "ignore::dirax.transforms.smooth.transform.SmoothingFallbackWarning"
)


def _values(record) -> list:
    """Every value a record holds, its sub-records and tuples opened."""
    out, todo = [], [record]
    while todo:
        value = todo.pop()
        out.append(value)
        if isinstance(value, tuple):
            todo.extend(value)
        elif dataclasses.is_dataclass(value) and not isinstance(value, Graph | MarchLoop):
            todo.extend(getattr(value, f.name) for f in dataclasses.fields(value))
    return out


@pytest.mark.parametrize("index", range(8))
def test_no_graph_has_a_dict_left(index):
    graph = _graphs()[index]
    assert not hasattr(graph, "meta")
    for f in dataclasses.fields(graph):
        assert not isinstance(getattr(graph, f.name), dict | list | set), f.name
    for value in _values(graph.record):
        assert not isinstance(value, dict | list | set), value


@pytest.mark.parametrize("index", range(8))
def test_records_are_frozen(index):
    graph = _graphs()[index]
    for value in _values(graph.record):
        if dataclasses.is_dataclass(value):
            assert type(value).__dataclass_params__.frozen, type(value).__name__
    with pytest.raises(dataclasses.FrozenInstanceError):
        graph.record = GraphRecord()
    with pytest.raises(dataclasses.FrozenInstanceError):
        graph.record.smoothed = True
    if graph.record.sums is not None:
        with pytest.raises(dataclasses.FrozenInstanceError):
            graph.record.sums.pad = (1, 1)


def test_a_traced_program_records_its_shape_and_loops():
    assert disk.graph.record == GraphRecord(traced=Traced(0, ()))
    (loop,) = march_loops(ball.graph)
    assert isinstance(loop, MarchLoop) and ball.graph.record.traced == Traced(0, ())
    assert without_loops(ball.graph.record) == GraphRecord(traced=Traced(0, ()))


def test_gradient_outputs_are_typed_data_not_parsed_names():
    graph = adelta_transform(disk.graph)
    comps = (ParamComponent("c", 0), ParamComponent("c", 1), ParamComponent("r", 0))
    assert graph.record.gradient.wrt == comps
    assert graph.record.gradient.outputs_of("c") == [0, 1]
    assert graph.record.gradient.outputs_of("r") == [2]
    assert set(graph.record.gradient.dirac) == set(comps)
    assert graph.record.sums == Sums((0, 1, 2), (0, 0))
    assert isinstance(graph.record.flip_free, FlipFree)
    # a gradient map keeps the typed names of the outputs it keeps, and sums nothing
    r_map = field_outputs(graph, graph.record.gradient.outputs_of("r"))
    assert r_map.record.gradient.wrt == (ParamComponent("r", 0),)
    assert sums_of(r_map) == Sums((), (0, 0)) and flip_free_of(r_map) is None
    # the extra field output is no parameter's adjoint, and the twin (which lacks it) is absent
    chosen = adelta_transform(disk.graph, AdeltaOptions(emit_axis_choice=True))
    assert chosen.record.gradient.wrt == (*comps, None)
    assert chosen.output_names[-1] == "axis_choice" and flip_free_of(chosen) is None


def test_a_gradient_record_must_name_every_output():
    b = GraphBuilder()
    record = GraphRecord(gradient=ad_transform(disk.graph).record.gradient)
    with pytest.raises(ValueError, match="every output"):
        Graph("bad", (b.leaf(Op.AXIS, 0),), ("x", "y"), disk.params, record=record)
