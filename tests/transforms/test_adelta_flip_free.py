"""The Aδ transform's flip-free record (ir.flip_free): wherever no routed condition flips along
a half kernel, the Aδ densities are the AD densities, so a backend may use the cheap ones."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import dirax as dx
from dirax.backends import numpy_ref
from dirax.compile import compile_graph
from dirax.ir import Graph, GraphBuilder, Op, ParamSpec
from dirax.ir.flip_free import flip_free_of
from dirax.shaders import circle
from dirax.transforms.adelta import AdeltaOptions, adelta_transform
from dirax.transforms.reverse import field_outputs
from tests.transforms.test_ad import PARAMS, SHAPE

# steps that keep every rule but the jump's free of neighbour reads: selects, Boolean
# conditions, sums of discontinuous values, products with a constant
STEPS = ("select", "and", "or", "not", "add", "scale")
recipes = st.lists(
    st.tuples(st.sampled_from(STEPS), *(st.integers(0, 50) for _ in range(4))),
    min_size=1,
    max_size=8,
)


def make_program(recipe):
    @dx.program(params={"a": dx.param(0.4), "b": dx.param((0.3, -0.7))})
    def prog(x, y, p):
        smooth = [
            x * 0.3 - 1.2 + p.a,
            y * 0.25 - p.b.x * 3.0,
            dx.sin(x * 0.7 + p.b.y),
            (x - 4.0) ** 2 + (y - 3.0) ** 2 - p.a * 10.0,
        ]
        conds = [smooth[0] > smooth[2], smooth[3] < 0.0]
        values = [smooth[1], p.a, p.b.y]
        for op, i, j, k, m in recipe:
            pick = values[k % len(values)], values[m % len(values)]
            if op == "select":
                values.append(dx.select(conds[i % len(conds)], *pick))
            elif op == "and":
                conds.append(conds[i % len(conds)] & (smooth[j % 4] > smooth[k % 4]))
            elif op == "or":
                conds.append(conds[i % len(conds)] | (smooth[j % 4] < 0.5))
            elif op == "not":
                conds.append(~conds[i % len(conds)])
            elif op == "add":
                values.append(pick[0] + pick[1])
            else:
                values.append(pick[0] * 2.5)
        return dx.vec2(values[-1], dx.select(conds[-1], values[-2], smooth[0]))

    return prog


def cotangent(seed):
    cot = np.random.default_rng(seed).normal(size=(SHAPE[1], SHAPE[0], 2))
    return {f"cot:{i}": cot[..., i] for i in range(2)}


def fields(graph, inputs):
    return numpy_ref.evaluate(field_outputs(graph), SHAPE, PARAMS, inputs, dtype=np.float64).fields


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(recipe=recipes, seed=st.integers(0, 2**16))
def test_unflagged_samples_have_the_ad_densities(recipe, seed):
    graph = compile_graph(make_program(recipe), "adelta")
    record = flip_free_of(graph)
    assert record is not None
    inputs = cotangent(seed)
    full = fields(graph, inputs)
    *masked, flagged = fields(record.masked, inputs)
    assert set(np.unique(flagged)) <= {0.0, 1.0}
    free = flagged == 0.0
    for got, want in zip(masked, full, strict=True):
        np.testing.assert_allclose(got[free], want[free], rtol=1e-12, atol=1e-12)
        assert np.all(got[~free] == 0.0)


def test_a_program_with_edges_has_flagged_samples_and_the_sums_split():
    graph = compile_graph(make_program([("select", 0, 0, 0, 1), ("select", 1, 0, 3, 2)]), "adelta")
    record = flip_free_of(graph)
    inputs = cotangent(3)
    full = fields(graph, inputs)
    *masked, flagged = fields(record.masked, inputs)
    assert 0 < flagged.sum() < flagged.size
    sums = numpy_ref.evaluate(graph, SHAPE, PARAMS, inputs, dtype=np.float64).sums
    for total, f, m in zip(sums, full, masked, strict=True):
        split = np.sum(m) + np.sum(f[flagged == 1.0])
        assert np.isclose(float(total), split, rtol=1e-12, atol=1e-12)


def _record(body):
    @dx.program(params={"t": dx.param(0.3)}, axes=("x", "y"))
    def prog(x, y, p):
        return body(x, y, p.t)

    return flip_free_of(compile_graph(prog, "adelta"))


def test_rules_that_read_neighbours_elsewhere_give_no_record():
    def step(x, t):
        return dx.select(x - 4.0 + t > 0.0, 1.0, 0.0)

    assert _record(lambda x, y, t: step(x, t) * 2.0) is not None  # constant factor
    assert _record(lambda x, y, t: step(x, t) * (x * 0.1)) is None  # averaged product
    assert _record(lambda x, y, t: dx.sin(step(x, t) + x * t)) is None  # secant
    assert _record(lambda x, y, t: x * t) is None  # no Dirac parameter: no half kernels


def test_a_copied_graph_does_not_use_the_record():
    @dx.program(params={"t": dx.param(0.3)}, axes=("x", "y"))
    def prog(x, y, p):
        return dx.select(x - 4.0 + p.t > 0.0, 1.0, 0.0)

    graph = prog.graph
    plain = adelta_transform(graph)
    assert flip_free_of(plain) is not None
    assert flip_free_of(field_outputs(plain)) is None  # a gradient map: no summed outputs
    with_choice = adelta_transform(graph, AdeltaOptions(emit_axis_choice=True))
    assert flip_free_of(with_choice) is None  # the twin has no axis_choice output


def test_the_biased_product_rule_keeps_the_record_where_it_reads_no_neighbour():
    # biased: d(g h) = h_c dg + g_n dh, so only a factor with parameters reads a neighbour
    @dx.program(params={"t": dx.param(0.3)}, axes=("x", "y"))
    def halved(x, y, p):
        return dx.select(x - 4.0 + p.t > 0.0, 1.0, 0.0) * 0.5

    @dx.program(params={"t": dx.param(0.3)}, axes=("x", "y"))
    def ramped(x, y, p):
        return dx.select(x - 4.0 + p.t > 0.0, 1.0, 0.0) * (x * 0.1 + p.t)

    biased = AdeltaOptions(product_rule="biased")
    assert flip_free_of(adelta_transform(halved.graph, biased)) is not None
    assert flip_free_of(adelta_transform(ramped.graph, biased)) is None


def test_a_program_that_reads_neighbours_itself_gets_no_record():
    # out = [g > 0] read one sample over: the AD rule of NEIGHBOR moves adjoints between
    # samples, so a jump weight could land where nothing is flagged
    b = GraphBuilder()
    g = b.node(
        Op.SUB, b.node(Op.ADD, b.leaf(Op.AXIS, 0), b.leaf(Op.AXIS, 1)), b.leaf(Op.PARAM, ("p", 0))
    )
    shifted = b.node(Op.NEIGHBOR, g, arg=(1, -1))
    out = b.node(Op.SELECT, b.node(Op.GT, shifted, b.const(0.0)), b.const(1.0), b.const(0.0))
    spec = ParamSpec("p", 1, (10.3,), (0.0,), (20.0,))
    graph = Graph("reads_neighbours", (out,), ("x", "y"), (spec,))
    assert flip_free_of(adelta_transform(graph)) is None


def test_a_disk_centred_on_a_sample_has_finite_gradients():
    # the centre sample has distance 0, where d sqrt = inf: the zero jump weight that reaches
    # it must stay 0 (it was NaN), so the reference and the sparse JAX lowering agree
    params = {"cx": np.array([64.5]), "cy": np.array([64.5]), "r": np.array([30.0])}
    params["color"] = np.array([1.0, 0.5, 0.25])
    cot = np.ones((128, 128, 3))
    want = circle.vjp(params, cot, method="adelta", backend="numpy", dtype="float64")
    got = circle.vjp(params, cot, method="adelta", backend="jax")
    for name in ("cx", "cy", "r"):
        assert np.all(np.isfinite(want[name])), name
        np.testing.assert_allclose(got[name], want[name], rtol=1e-4, atol=1e-3)
    assert abs(float(want["cx"])) < 1e-6 and float(want["r"]) > 0.0


def test_the_flags_are_where_some_condition_differs_from_a_neighbour():
    # 30 diagonal stripes: more conditions than one float code packs (CODE_BITS = 24), so the
    # flags of the last six come from a second code
    thresholds = [1.3 + 0.7 * i for i in range(30)]

    @dx.program(params={"t": dx.param(0.3)}, axes=("x", "y"))
    def stripes(x, y, p):
        total = 0.0
        for i, c in enumerate(thresholds):
            total = total + dx.select(x + 0.37 * y + p.t * 0.1 > c, 1.0 + i, 0.0)
        return total

    masked = flip_free_of(compile_graph(stripes, "adelta")).masked
    flags_only = Graph(
        "flags", masked.outputs[-1:], masked.axes, masked.params, ("flagged",), masked.inputs
    )
    w, h = 24, 16
    (flagged,) = numpy_ref.evaluate(
        flags_only, (w, h), {"t": np.array([0.3])}, {"cot:0": np.ones((h, w))}
    ).fields
    y, x = np.mgrid[0:h, 0:w] + 0.5
    conds = np.stack([x + 0.37 * y + 0.03 > c for c in thresholds])  # (30, H, W)
    padded = np.pad(conds, ((0, 0), (1, 1), (1, 1)), mode="edge")  # NEIGHBOR clamps at the edge

    def differs(first, last):
        out = np.zeros((h, w), bool)
        for dy, dx_ in ((0, -1), (0, 1), (-1, 0), (1, 0)):
            shifted = padded[first:last, 1 + dy : 1 + dy + h, 1 + dx_ : 1 + dx_ + w]
            out |= np.any(shifted != conds[first:last], axis=0)
        return out

    assert (differs(24, 30) & ~differs(0, 24)).any()  # samples only the second code flags
    np.testing.assert_array_equal(flagged == 1.0, differs(0, 30))
