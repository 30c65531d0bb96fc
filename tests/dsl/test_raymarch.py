"""`dx.raymarch` forward: the unrolled sphere tracer against closed-form ray-sphere and ray-box
intersections, its outputs (t, hit, position, normal, label), and how it is recorded in the IR."""

from __future__ import annotations

import numpy as np

import dirax as dx
from dirax.ir.regions import march_loops

S = 0.05  # world units per pixel of the orthographic camera
W = 40


def ortho(x, y):
    return dx.vec3((x - W / 2) * S, (W / 2 - y) * S, -3.0), dx.vec3(0.0, 0.0, 1.0)


@dx.program(params={"r": dx.param(0.7), "c": dx.param((0.1, -0.05, 0.2))})
def sphere(x, y, p):
    o, d = ortho(x, y)
    h = dx.raymarch(lambda q: dx.length(q - p.c) - p.r, o, d, steps=48, t_max=10.0)
    hit = dx.select(h.hit, 1.0, 0.0)
    return dx.vec4(hit, dx.select(h.hit, h.t, -1.0), h.normal.z, h.position.x * hit)


def closed_form(r=0.7, c=(0.1, -0.05, 0.2)):
    x = (np.arange(W) + 0.5 - W / 2) * S
    y = (W / 2 - (np.arange(W) + 0.5)) * S
    px, py = np.meshgrid(x, y)
    rho2 = (px - c[0]) ** 2 + (py - c[1]) ** 2
    inside = rho2 < r**2
    t = (c[2] + 3.0) - np.sqrt(np.maximum(r**2 - rho2, 0.0))
    nz = -(np.sqrt(np.maximum(r**2 - rho2, 0.0))) / r
    return inside, t, nz, px, rho2 < (0.9 * r) ** 2


def test_sphere_hits_t_and_normal_match_the_closed_form():
    img = sphere.render(W, W, backend="numpy", dtype=np.float64)
    inside, t, nz, px, core = closed_form()
    hit = img[..., 0] > 0.5
    # the hit test may differ only on the silhouette's ring of pixels
    assert np.sum(hit != inside) <= 4
    assert np.all(hit[core])
    # grazing rays converge slowest: t is within 4e-4 t / cos of the surface there; the core
    # (90% of the radius) is tight
    assert np.abs(img[..., 1][core] - t[core]).max() < 1e-3
    assert np.abs(img[..., 2][core] - nz[core]).max() < 2e-2
    assert np.abs(img[..., 3][core] - px[core]).max() < 1e-9  # position = o + t d


def test_jax_renders_like_the_numpy_reference():
    a = sphere.render(W, W, backend="numpy")
    b = sphere.render(W, W, backend="jax")
    assert np.mean(np.abs(a - b) > 1e-3) < 0.01


def test_label_shares_the_sdf_branching():
    @dx.program(params={"gap": dx.param(0.6)})
    def two(x, y, p):
        o, d = ortho(x, y)

        def sdf(q):
            a = dx.length(q - dx.vec3(-p.gap, 0.0, 0.0)) - 0.5
            b = dx.length(q - dx.vec3(p.gap, 0.0, 0.0)) - 0.5
            return dx.min(a, b), dx.select(a < b, 1.0, 2.0)

        h = dx.raymarch(sdf, o, d, steps=40, t_max=10.0)
        return dx.select(h.hit, h.label, 0.0)

    img = two.render(W, W, backend="numpy")
    assert set(np.unique(img)) == {0.0, 1.0, 2.0}
    assert np.all(img[:, : W // 2][img[:, : W // 2] > 0] == 1.0)
    assert np.all(img[:, W // 2 :][img[:, W // 2 :] > 0] == 2.0)


def test_the_loop_is_recorded_unless_unrolled():
    graph = sphere.graph
    (loop,) = march_loops(graph)
    assert len(loop.fx0) == 2 and len(loop.outputs) == 5  # t, hit, three normal components

    @dx.program(params={"r": dx.param(0.7)})
    def unrolled(x, y, p):
        o, d = ortho(x, y)
        h = dx.raymarch(lambda q: dx.length(q) - p.r, o, d, steps=8, gradient="unrolled")
        return dx.select(h.hit, 1.0, 0.0)

    assert march_loops(unrolled.graph) == ()


def test_graph_grows_linearly_with_the_step_count():
    def nodes(steps):
        @dx.program(params={"r": dx.param(0.7)})
        def s(x, y, p):
            o, d = ortho(x, y)
            h = dx.raymarch(lambda q: dx.length(q) - p.r, o, d, steps=steps)
            return dx.select(h.hit, 1.0, 0.0)

        return len(s.graph.nodes)

    n4, n16, n28 = nodes(4), nodes(16), nodes(28)
    assert n28 - n16 == n16 - n4  # the same nodes per step: one SDF body and the bookkeeping
    assert (n16 - n4) / 12 <= 20


def test_smoothing_drops_the_loop_records_and_smooths_the_unrolled_loop():
    import warnings

    from dirax.compile import compile_graph

    assert march_loops(compile_graph(sphere))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # comparisons without a rule fall back to MC
        aa = dx.smooth(sphere, rule="none")
        graph = aa.graph()
        img = aa.render(W, W, backend="numpy")
    assert not march_loops(graph) and graph.record.smoothed
    hit = sphere.render(W, W, backend="numpy")[..., 0]
    assert np.isfinite(img).all() and np.mean(np.abs(img[..., 0] - hit) > 0.5) < 0.02
