"""A backend that cannot lower some ops lists every one of them in a single error."""

from __future__ import annotations

import pytest

import dirax as dx
from dirax.backends.common import check_supported
from dirax.errors import DiraxError, UnsupportedOpError
from dirax.ir.ops import Op
from dirax.shaders import olympic_rings, rectangle


def test_every_unsupported_op_is_listed_at_once():
    graph = rectangle.graph
    used = {n.op for n in graph.nodes}
    missing = {Op.SIN, Op.COS, Op.AND, Op.SELECT}
    assert missing <= used
    with pytest.raises(UnsupportedOpError) as info:
        check_supported(graph, frozenset(used - missing), "toy")
    message = str(info.value)
    assert "the toy backend cannot lower 4 op(s)" in message
    for op in missing:
        assert op.name.lower() in message
    assert "rectangle.py" in message  # where the first use of each op is
    assert "backend='numpy'" in message  # what to do instead


def test_counts_are_reported():
    graph = olympic_rings.graph
    used = frozenset(n.op for n in graph.nodes)
    with pytest.raises(UnsupportedOpError, match=r"sqrt \(10 nodes"):
        check_supported(graph, used - {Op.SQRT}, "toy")


def test_supported_graph_passes():
    graph = rectangle.graph
    check_supported(graph, frozenset(n.op for n in graph.nodes), "toy")


def test_unknown_backend():
    with pytest.raises(DiraxError, match="unknown backend 'cuda'.*numpy, jax"):
        dx.program(params={"a": dx.param(1.0)})(lambda x, y, p: p.a).render(2, 2, backend="cuda")
