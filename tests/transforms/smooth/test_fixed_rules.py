"""The rules that state a node's statistics instead of approximating them: "linear" (the
value at the sample, σ² = Σ_a (∂f/∂x_a)² σ_a²) and "exact" (the value, σ² = 0); nodes read
only by them get no statistics (`needed_nodes`); a program's own `smooth_rules` win over the
caller's rules unless `program_rules=False`."""

from __future__ import annotations

import numpy as np
import pytest

import dirax as dx
from dirax.backends import numpy_ref
from dirax.compile import compile_graph
from dirax.errors import SmoothingError
from dirax.ir.graph import topo_order
from dirax.ir.ops import Op
from dirax.transforms.smooth import (
    FIXED_RULES,
    RULES,
    NodeRule,
    SmoothOptions,
    needed_nodes,
    smooth_transform,
)

SIGMA = (0.5, 0.25)


@dx.program()
def bent(x, y, p):
    r = dx.sqrt(x * x + 0.5 * y * y + 1.0)  # the "feature": a smooth function of the axes
    return dx.select(r > 6.0, dx.fract(r * 0.7), 0.25)


def _nodes(op: Op):
    return [n for n in compile_graph(bent).nodes if n.op is op]


def _stats(rules):
    options = SmoothOptions(sigma=SIGMA, rules=rules, with_variance=True)
    graph = smooth_transform(compile_graph(bent), options)
    out = numpy_ref.evaluate(graph, (12, 10), {}, dtype=np.float64)
    return [np.asarray(f) for f in out.fields]


def test_fixed_rules_are_not_tuning_choices():
    assert set(FIXED_RULES) == {"linear", "exact"} and not set(FIXED_RULES) & set(RULES)


def test_linear_gives_the_value_and_the_linearised_variance():
    probe = dx.program()(lambda x, y, p: dx.sqrt(x * x + 0.5 * y * y + 1.0))
    (psqrt,) = [n for n in compile_graph(probe).nodes if n.op is Op.SQRT]
    options = SmoothOptions(sigma=SIGMA, rules={psqrt.id: "linear"}, with_variance=True)
    smoothed = smooth_transform(compile_graph(probe), options)
    mean, var = numpy_ref.evaluate(smoothed, (12, 10), {}, dtype=np.float64).fields
    x, y = np.meshgrid(np.arange(12) + 0.5, np.arange(10) + 0.5)
    r = np.sqrt(x * x + 0.5 * y * y + 1.0)
    np.testing.assert_allclose(mean, r, rtol=1e-12)
    expected = (x / r) ** 2 * SIGMA[0] ** 2 + (0.5 * y / r) ** 2 * SIGMA[1] ** 2
    np.testing.assert_allclose(var, expected, rtol=1e-12)
    # the Gaussian rule's own estimate differs (sqrt by the box kernel, squares by He_2)
    gauss = smooth_transform(compile_graph(probe), SmoothOptions(sigma=SIGMA, with_variance=True))
    g_mean, _ = numpy_ref.evaluate(gauss, (12, 10), {}, dtype=np.float64).fields
    assert np.abs(g_mean - r).max() > 1e-3


def test_exact_keeps_a_comparison_crisp():
    (gt,) = _nodes(Op.GT)
    soft, _ = _stats({})
    crisp, crisp_var = _stats({gt.id: "exact"})
    x, y = np.meshgrid(np.arange(12) + 0.5, np.arange(10) + 0.5)
    outside = np.sqrt(x * x + 0.5 * y * y + 1.0) <= 6.0
    np.testing.assert_array_equal(crisp[outside], 0.25)  # exactly the other branch
    assert np.all(crisp_var[outside] == 0.0)
    assert np.abs(soft[outside] - 0.25).max() > 1e-3  # the Gaussian rule blurs the edge


def test_nodes_read_only_by_fixed_nodes_need_no_statistics():
    graph = compile_graph(bent)
    (sqrt,) = _nodes(Op.SQRT)
    rules = {n.id: NodeRule() for n in graph.nodes if n.src}
    above = {s.id for s in sqrt.src}
    assert above <= needed_nodes(graph, rules)
    rules[sqrt.id] = NodeRule("linear")
    needed = needed_nodes(graph, rules)
    assert sqrt.id in needed and not above & needed


def test_a_programs_own_rules_win_unless_dropped():
    (gt,) = _nodes(Op.GT)

    @dx.program()
    def marked(x, y, p):
        return bent.fn(x, y, p)

    marked.smooth_rules = {gt.id: "exact"}  # same trace, same node ids as `bent`
    x, y = np.meshgrid(np.arange(12) + 0.5, np.arange(10) + 0.5)
    outside = np.sqrt(x * x + 0.5 * y * y + 1.0) <= 6.0
    own = dx.smooth(marked, rules={gt.id: "mc:4"}).render(12, 10, backend="numpy")
    np.testing.assert_array_equal(own[outside], np.float32(0.25))
    dropped = dx.smooth(marked, program_rules=False).render(12, 10, backend="numpy")
    assert np.abs(dropped[outside] - 0.25).max() > 1e-3
    marked.smooth_rules = ["exact"]
    with pytest.raises(SmoothingError, match="smooth_rules"):
        dx.smooth(marked)


def test_tunable_nodes_leave_out_fixed_and_unread_nodes():
    from dirax.smoothing import tunable_nodes

    (sqrt,) = _nodes(Op.SQRT)
    graph = compile_graph(bent)
    inner = {n.id for n in graph.nodes if n.src}
    assert set(tunable_nodes(bent)) == inner  # every inner node depends on x or y here

    @dx.program()
    def marked(x, y, p):
        return bent.fn(x, y, p)

    marked.smooth_rules = {sqrt.id: "linear"}
    below_sqrt = {n.id for n in topo_order((sqrt,))}  # read by the feature alone
    tunable = set(tunable_nodes(marked))
    assert tunable == inner - below_sqrt and tunable
    # σ = 0 along y: nodes of y alone are exact, not tunable
    only_y = next(  # 0.5 * y
        n
        for n in graph.nodes
        if n.op is Op.MUL and {(s.op, s.arg) for s in n.src} == {(Op.CONST, 0.5), (Op.AXIS, 1)}
    )
    assert only_y.id in tunable_nodes(bent)
    assert only_y.id not in tunable_nodes(bent, sigma=(0.5, 0.0))


def test_a_fixed_node_of_unsmoothed_axes_is_its_value():
    @dx.program()
    def tall(x, y, p):
        return dx.sqrt(y * y + 1.0) + x

    (sqrt,) = [n for n in compile_graph(tall).nodes if n.op is Op.SQRT]
    options = SmoothOptions(sigma=(0.5, 0.0), rules={sqrt.id: "linear"}, with_variance=True)
    graph = smooth_transform(compile_graph(tall), options)
    mean, var = numpy_ref.evaluate(graph, (4, 3), {}, dtype=np.float64).fields
    x, y = np.meshgrid(np.arange(4) + 0.5, np.arange(3) + 0.5)
    np.testing.assert_allclose(mean, np.sqrt(y * y + 1.0) + x, rtol=1e-12)
    np.testing.assert_allclose(var, 0.25, rtol=1e-12)  # only x's σ² = 0.5²
