"""The verifier catches malformed graphs; the text dump is readable and complete."""

import pytest

import dirax as dx
from dirax.errors import IRVerificationError
from dirax.ir import Graph, GraphBuilder, Op, ParamSpec, dump, verify


def _spec(name, size=1):
    return ParamSpec(name, size, (0.0,) * size, (-1.0,) * size, (1.0,) * size, size > 1)


def test_well_formed_graph_passes():
    b = GraphBuilder()
    x = b.leaf(Op.AXIS, 0)
    p = b.leaf(Op.PARAM, ("a", 0))
    g = Graph("g", (b.node(Op.MUL, x, p),), ("x",), (_spec("a"),))
    assert verify(g) is g


@pytest.mark.parametrize(
    "make, phrase",
    [
        (lambda b: b.leaf(Op.PARAM, ("nope", 0)), "names no declared parameter"),
        (lambda b: b.leaf(Op.PARAM, ("a", 3)), "index out of range"),
        (lambda b: b.leaf(Op.AXIS, 5), "outside axes"),
        (lambda b: b.leaf(Op.INPUT, "cot:9"), "not listed in graph.inputs"),
        (lambda b: b.node(Op.NEIGHBOR, b.leaf(Op.AXIS, 0), arg=(0, 0)), "nonzero offset"),
        (lambda b: b.node(Op.LT, b.leaf(Op.AXIS, 0), b.const(0.0)), "outputs must be float"),
    ],
)
def test_malformed_graphs_are_reported(make, phrase):
    b = GraphBuilder()
    g = Graph("bad", (make(b),), ("x",), (_spec("a"),))
    with pytest.raises(IRVerificationError, match=phrase):
        verify(g)


def test_dump_names_params_axes_ops_and_user_lines():
    @dx.program(params={"r": dx.param(2.0), "c": dx.param((1.0, 0.5, 0.0))})
    def prog(x, y, p):
        return dx.select(x * x + y * y < p.r, p.c, dx.vec3(0.0))

    text = dump(prog.graph)
    assert "graph prog(axes: x, y; params: r, c[3])" in text
    assert "param c[1]" in text and "axis y" in text
    assert "select" in text and "lt" in text
    assert "test_verify_printer.py:" in text  # the user's line
    assert text.count("out channel") == 3
