"""The trace_features transform (spec ch. 6 §12 Tier A 1-5, 7 at the IR level): what a program
trace keeps, in which order, and the two fills."""

from __future__ import annotations

import math

import numpy as np
import pytest

import dirax as dx
from dirax.compile import CompileOptions, compile_graph
from dirax.ir.ops import Op
from dirax.transforms.trace import TraceOptions, trace_features, trace_layout


def mandelbrot(iterations: int):
    """The escape-time loop as a Python loop (unrolled when traced): select carries z."""

    @dx.program(params={"cx": dx.param(-0.6, lo=-2, hi=2), "zoom": dx.param(0.06, lo=0, hi=1)})
    def mandel(x, y, p):
        c_re = (x - 8.0) * p.zoom + p.cx
        c_im = (y - 8.0) * p.zoom
        zx, zy, n = c_re, c_im, 0.0 * x
        for _ in range(iterations):
            zx2 = zx * zx
            zy2 = zy * zy
            done = zx2 + zy2 > 4.0
            new_zx = zx2 - zy2 + c_re
            new_zy = 2.0 * zx * zy + c_im
            zx = dx.select(done, zx, new_zx)
            zy = dx.select(done, zy, new_zy)
            n = n + dx.select(done, 0.0, 1.0)
        v = n / iterations
        return dx.vec3(v, v * v, zx * 0.1)

    return mandel


def marcher(steps: int):
    @dx.program(params={"r": dx.param(3.0, lo=1, hi=6)})
    def sphere(x, y, p):
        def sdf(q):
            return dx.length(q) - p.r  # the SDF's own line

        o = dx.vec3((x - 8.0) * 0.5, (y - 8.0) * 0.5, -10.0)
        loop = dx.raymarch(sdf, o, dx.vec3(0.0, 0.0, 1.0), steps=steps)
        shade = dx.select(loop.hit, loop.normal.z * -1.0 + 0.2, 0.0)
        return dx.vec3(shade, loop.t * 0.01, shade * 0.5)

    return sphere


def layout(program, **options):
    return trace_layout(compile_graph(program), TraceOptions(**options))


def nodes_by_id(program):
    return {n.id: n for n in compile_graph(program).nodes}


def test_both_branches_of_a_select_are_traced():
    @dx.program()
    def branches(x, y, p):
        a = dx.sin(x * y)
        b = dx.cos(x + y)
        return dx.select(x > y, a, b)

    ops = [c.op for c in layout(branches).channels]
    assert "sin" in ops and "cos" in ops and "gt" in ops
    assert layout(branches).channels[0].role == "output"


def test_constants_duplicates_and_affine_neighbours_are_dropped():
    @dx.program()
    def reduced(x, y, p):
        u = dx.sin(x * y)
        again = dx.sin(x * y)  # a duplicate subexpression
        v = u + 3.0  # constant offset of u
        w = 2.0 * u  # constant scaling of u
        return v * w + again * dx.cos(y)

    lay = layout(reduced)
    graph_nodes = nodes_by_id(reduced)
    assert all(c.op != "const" for c in lay.channels)
    sines = [c for c in lay.channels if c.op == "sin"]
    assert len(sines) == 1  # the duplicate is one node
    u = sines[0].node_id
    users = [n for n in graph_nodes.values() if any(s.id == u for s in n.src)]
    affine = [n for n in users if n.op in (Op.ADD, Op.MUL) and any(s.op is Op.CONST for s in n.src)]
    assert len(affine) == 2  # u + 3 and 2 u exist in the graph...
    kept = {c.node_id for c in lay.channels}
    assert not kept & {n.id for n in affine}  # ...but not in the trace
    labels = [label for label, _ in lay.stages]
    assert labels[1] == "without constants" and "offsets" in labels[3]


def test_builtin_internals_are_dropped_and_their_results_kept():
    @dx.program(params={"e": dx.param(3.0, lo=0, hi=8)})
    def builtins(x, y, p):
        s = dx.smoothstep(p.e, 12.0, x)
        n = dx.normalize(dx.vec3(x, y, 1.0))
        return dx.vec3(s * y, n.x + n.y, n.z * x)

    lay = layout(builtins)
    graph = compile_graph(builtins)
    made_by = {n.id: n.loc.builtin for n in graph.nodes if n.loc is not None and n.loc.builtin}
    assert len(made_by) > 8  # smoothstep's clamp and ramp, normalize's dot, sqrt, divisions
    traced = [c for c in lay.channels if c.node_id in made_by]
    # only what the calls return: smoothstep's value and normalize's three components
    assert sorted(c.op for c in traced) == ["div", "div", "div", "mul"]
    assert all(c.loc.builtin for c in traced)


def test_fixed_length_whatever_the_pixel_or_parameters():
    program = mandelbrot(6)
    tr = dx.trace(program, target=None)
    a = tr.render(8, 6, {"cx": -0.6}, whiten=False)
    b = tr.render(8, 6, {"cx": 0.4, "zoom": 0.3}, whiten=False)  # escapes early almost everywhere
    assert a.shape == b.shape == (6, 8, len(tr))
    assert np.isfinite(a).all() and np.isfinite(b).all()


def test_raymarch_loop_logs_its_last_iteration_only():
    short, long = layout(marcher(8), target=None), layout(marcher(24), target=None)
    graph = compile_graph(marcher(24))
    assert len(graph.record.loops) == 1 and len(graph.nodes) > len(compile_graph(marcher(8)).nodes)
    assert len(short) == len(long)  # 16 more iterations, not one channel more
    before, after = dict(long.stages)["without constant offsets and scalings"], len(long)
    assert before - after > 16 * 3  # the iterations were in the graph and were dropped
    sdf_line = [c for c in long.channels if "dx.length(q) - p.r" in c.where]
    assert sdf_line  # the SDF at the final position stays
    loop = graph.record.loops[0]
    assert loop.t.id in {c.node_id for c in long.channels}


def test_mandelbrot_loop_logs_every_iteration():
    small, large = layout(mandelbrot(4), target=None), layout(mandelbrot(8), target=None)
    per_iteration = (len(large) - len(small)) / 4
    assert per_iteration >= 5  # zx2, zy2, |z|^2, done, new z, selects, counter
    assert (
        dict(large.stages)["last iteration of iterative-improvement loops"]
        == dict(large.stages)["without constant offsets and scalings"]
    )


def test_uniform_subsampling_keeps_outputs_and_order():
    program = mandelbrot(40)
    full = layout(program, target=None)
    sub = layout(program, target=200)
    pool = len(full) - full.outputs
    best = min(range(1, pool + 1), key=lambda n: (abs(3 + math.ceil(pool / n) - 200), n))
    assert sub.stride == best > 1
    assert len(sub) == 3 + math.ceil(pool / best)
    assert [c.node_id for c in sub.channels[:3]] == [c.node_id for c in full.channels[:3]]
    assert all(c.role == "output" for c in sub.channels[:3])
    inner = [c.node_id for c in full.channels[3:]]
    assert [c.node_id for c in sub.channels[3:]] == inner[::best]


def test_channel_names_carry_node_op_and_source_line():
    graph = compile_graph(mandelbrot(3), options=CompileOptions(transform="trace_features"))
    lay = layout(mandelbrot(3))
    assert graph.output_names == tuple(c.name for c in lay.channels)
    named = [c for c in lay.channels if "zx2 = zx * zx" in c.where]
    assert named and named[0].name.startswith(f"c{named[0].index} %{named[0].node_id} mul @ ")
    assert "test_trace.py:" in named[0].name


def test_zero_fill_differs_only_in_masked_entries():
    program = mandelbrot(8)
    final = trace_features(compile_graph(program), TraceOptions(target=None, fill="final"))
    zero = trace_features(compile_graph(program), TraceOptions(target=None, fill="zero"))
    assert final.output_names == zero.output_names
    from dirax.backends import numpy_ref

    params = {"cx": np.array([-0.6]), "zoom": np.array([0.2])}
    a = np.stack(numpy_ref.evaluate(final, (12, 10), params).fields)
    b = np.stack(numpy_ref.evaluate(zero, (12, 10), params).fields)
    assert np.array_equal(a[:3], b[:3])  # the RGB, bit for bit
    differs = a != b
    assert differs.any()  # escaped pixels: their later iterations are masked
    assert (b[differs] == 0).all()  # where they differ, the zero fill wrote 0


def test_no_subsampling_of_a_small_trace():
    lay = layout(mandelbrot(2), target=200)
    assert lay.stride == 1 and len(lay) == len(layout(mandelbrot(2), target=None))


@pytest.mark.parametrize("bad", [{"fill": "ones"}, {"target": 0}, {"target": 2.5}])
def test_bad_options(bad):
    from dirax.transforms.trace import TraceFeaturesError

    with pytest.raises(TraceFeaturesError):
        TraceOptions(**bad)


def python_marcher(steps: int):
    """A ray march written as a Python loop: t_n = t_{n-1} + d (Def 16), hit dependent on it."""

    @dx.program(params={"r": dx.param(3.0, lo=1, hi=6)})
    def sphere(x, y, p):
        ox, oy = (x - 8.0) * 0.5, (y - 8.0) * 0.5
        t, hit = 0.0 * x, 0.0 * x
        for _ in range(steps):
            d = dx.sqrt(ox * ox + oy * oy + (t - 10.0) * (t - 10.0)) - p.r
            hit = dx.select(d < 0.01, 1.0, hit)
            t = t + d
        return dx.vec3(hit, t * 0.05, hit * t)

    return sphere


def test_python_ray_march_loop_logs_its_last_iteration_only():
    short, long = layout(python_marcher(6), target=None), layout(python_marcher(12), target=None)
    assert len(short) == len(long)
    stages = dict(long.stages)
    assert stages["without constant offsets and scalings"] - len(long) > 6 * 4
    assert any("d = dx.sqrt" in c.where for c in long.channels)  # the last iteration's distance


def test_one_line_sums_are_not_loops():
    @dx.program()
    def sums(x, y, p):
        a = dx.sin(x) + dx.cos(y) + dx.sin(x * y) + dx.cos(x * y)
        return a * a

    ops = [c.op for c in layout(sums).channels]
    assert ops.count("sin") == 2 and ops.count("cos") == 2 and ops.count("add") == 3


@pytest.mark.parametrize("name", ["tf_raycast", "bricks", "rope", "fire"])
def test_loops_that_are_not_iterative_improvement_keep_every_iteration(name):
    """Nearest hit over boxes, sums of texture octaves, palette lookups: loop-carried, but
    no iterative additive variable feeding back (Def 19 fails), so nothing is dropped."""
    from dirax.loader import load_program

    stages = dict(layout(load_program(name), target=None).stages)
    assert (
        stages["last iteration of iterative-improvement loops"]
        == stages["without constant offsets and scalings"]
    )
