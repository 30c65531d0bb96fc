"""The RaymarchingLoop gradient (dissertation §3.1): Eq. 3.6 on silhouettes, Eq. 3.10 on CSG
creases, AD at the last iterate for t, against closed forms and finite differences.

Orthographic cameras (pixel size S world units), so image-space rates are closed forms: a
sphere's silhouette disk has area pi (R / S)^2 pixels, a crease at world x = X sits at pixel
X / S. Summing d pixel / d theta over a window that holds one edge gives (jump) * (d edge
position / d theta), per row.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import dirax as dx
from dirax.gradients import gradient_map

S = 0.05
W = 64
ONES = np.ones((W, W), np.float32)


def sphere_program(camera: str, steps: int = 40, gradient: str = "implicit"):
    @dx.program(params={"r": dx.param(1.0), "c": dx.param((0.1, -0.05, 0.0))})
    def sphere(x, y, p):
        if camera == "ortho":
            o = dx.vec3((x - W / 2) * S, (W / 2 - y) * S, -3.0)
            d = dx.vec3(0.0, 0.0, 1.0)
        else:  # pinhole at (0, 0, -4), focal length F pixels
            o = dx.vec3(0.0, 0.0, -4.0)
            d = dx.normalize(dx.vec3(x - W / 2, W / 2 - y, FOCAL))
        h = dx.raymarch(
            lambda q: dx.length(q - p.c) - p.r, o, d, steps=steps, t_max=12.0, gradient=gradient
        )
        return dx.select(h.hit, 1.0, 0.0)

    return sphere


FOCAL = 80.0  # pixels


def pinhole_area_rate(r: float, c) -> float:
    """d/dr of the silhouette's area in pixels for a pinhole camera at (0, 0, -4): the
    silhouette of a sphere at distance D is an ellipse; for a centred sphere a circle of
    radius F tan(asin(r / D)). Computed for the centred case by the exact derivative."""
    dist = math.dist((0.0, 0.0, -4.0), c)
    alpha = math.asin(r / dist)
    rho = FOCAL * math.tan(alpha)
    drho = FOCAL / math.cos(alpha) ** 2 / (dist * math.cos(alpha))
    return 2 * math.pi * rho * drho


def test_sphere_silhouette_orthographic_matches_the_perimeter_rate():
    """Sum of d coverage / d r = 2 pi R / S^2 within 3% per placement (spec T11), 12 random
    sub-pixel placements and radii; translations in the image plane sum to ~0."""
    program = sphere_program("ortho")
    rng = np.random.default_rng(0)
    errors = []
    for _ in range(12):
        r = rng.uniform(0.6, 1.4)
        c = (rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), rng.uniform(-0.5, 0.5))
        g = program.vjp({"r": r, "c": c}, ONES, method="adelta", backend="numpy")
        errors.append(float(g["r"]) / (2 * math.pi * r / S**2) - 1)
        # c is in world units (1 / S pixels): the 2D disk's bound of 2 pixels is 2 / S here
        assert abs(g["c"][0]) <= 2.0 / S and abs(g["c"][1]) <= 2.0 / S
        assert abs(g["c"][2]) <= 0.02 * float(g["r"])  # depth does not change coverage
    errors = np.array(errors)
    assert np.abs(errors).max() <= 0.03, errors
    assert abs(errors.mean()) <= 0.01, errors


def test_sphere_silhouette_pinhole_matches_the_perimeter_rate():
    program = sphere_program("pinhole")
    for r in (0.9, 1.25):
        c = (0.0, 0.0, 0.0)
        g = program.vjp({"r": r, "c": c}, ONES, method="adelta", backend="numpy")
        expected = pinhole_area_rate(r, c)
        assert float(g["r"]) == pytest.approx(expected, rel=0.03)


def test_ad_at_the_last_iterate_gives_dt_by_the_implicit_function_theorem():
    """Depth image: d t / d c_z = 1 and d t / d r = -1 / |n_z| on every hit (AD, no jumps)."""

    @dx.program(params={"r": dx.param(0.8), "c": dx.param((0.05, 0.0, 0.3))})
    def depth(x, y, p):
        o = dx.vec3((x - W / 2) * S, (W / 2 - y) * S, -3.0)
        h = dx.raymarch(lambda q: dx.length(q - p.c) - p.r, o, dx.vec3(0.0, 0.0, 1.0), steps=48)
        return dx.select(h.hit, h.t, 0.0)

    img = depth.render(W, W, backend="numpy", dtype=np.float64)
    hit = img > 0
    gz = gradient_map(depth, {}, "c", (W, W), method="ad", backend="numpy")[..., 2]
    gr = gradient_map(depth, {}, "r", (W, W), method="ad", backend="numpy")
    xs = (np.arange(W) + 0.5 - W / 2) * S
    px, py = np.meshgrid(xs - 0.05, -xs)
    nz = np.sqrt(np.maximum(0.8**2 - px**2 - py**2, 1e-12)) / 0.8
    core = hit & (px**2 + py**2 < 0.7**2)
    assert np.abs(gz[core] - 1.0).max() < 1e-4
    assert np.abs(gr[core] + 1.0 / nz[core]).max() < 1e-3
    assert np.all(gz[~hit] == 0.0)


R2 = 2**-0.5


@dx.program(params={"c0": dx.param(0.1), "c1": dx.param(-0.2)})
def wedge(x, y, p):
    """The ridge of two planes n0.p = c0 and n1.p = c1 (an intersection, max), seen from -z;
    each face shaded by its normal's x. The crease is at world x = (c1 - c0) / sqrt(2)."""
    o = dx.vec3((x - 24) * S, (8 - y) * S, -3.0)

    def sdf(q):
        return dx.max((-q.x - q.z) * R2 - p.c0, (q.x - q.z) * R2 - p.c1)

    h = dx.raymarch(sdf, o, dx.vec3(0.0, 0.0, 1.0), steps=32, t_max=20.0)
    return dx.select(h.hit, h.normal.x * 0.5 + 0.5, 0.0)


@pytest.mark.parametrize("name, sign", [("c0", -1.0), ("c1", 1.0)])
def test_plane_plane_crease_is_eq_3_10_exactly(name, sign):
    """Per row, the Dirac term equals (jump) * d x_d / d theta with x_d = (c1 - c0) / (sqrt 2 S):
    the 2x2 system of Eq. 3.10 is exact for planes (float64, 1e-5 relative)."""
    img = wedge.render(48, 16, backend="numpy", dtype=np.float64)
    m = gradient_map(wedge, {}, name, (48, 16), backend="numpy")
    jump = img[:, -1] - img[:, 0]  # right face minus left face
    dxd = sign / (2 * R2 * S)  # d x_d / d c (pixels)
    expected = -jump * dxd  # the edge moving right by dxd grows the left face
    assert np.allclose(m.sum(axis=1), expected, rtol=1e-5)
    assert np.count_nonzero(m) == 2 * 16  # the two samples beside the crease, every row


def box_program(width: int, size: float, steps: int = 40):
    @dx.program(
        params={
            "h": dx.param((0.5, 0.4, 0.45)),
            "c": dx.param((0.05, -0.03, 0.0)),
            "yaw": dx.param(0.6),
        }
    )
    def box(x, y, p):
        """A box (the intersection of six half-spaces: max of |q - c| - h) under an oblique
        orthographic camera, each face shaded by its normal."""
        cy, sy, cp, sp = dx.cos(p.yaw), dx.sin(p.yaw), math.cos(0.5), math.sin(0.5)
        fwd = dx.vec3(sy * cp, -sp, cy * cp)
        right = dx.vec3(cy, 0.0, -sy)
        up = dx.cross(fwd, right)
        o = right * ((x - width / 2) * size) + up * ((width / 2 - y) * size) - fwd * 3.0

        def sdf(q):
            a = dx.abs(q - p.c) - p.h
            return dx.max(dx.max(a.x, a.y), a.z)

        hit = dx.raymarch(sdf, o, fwd, steps=steps, t_max=10.0)
        light = dx.normalize(dx.vec3(0.3, 0.8, -0.5))
        shade = 0.2 + 0.7 * dx.abs(dx.dot(hit.normal, light)) + 0.1 * hit.normal.x
        return dx.select(hit.hit, shade, 0.0)

    return box


BOX_W, BOX_S = 48, 0.04


def test_box_interior_edge_matches_its_closed_form():
    """The vertical crease between the -x and -z faces: it moves by -cos(yaw) / S pixels per
    unit of h_x and +sin(yaw) / S per unit of h_z; per row the Dirac term is the colour jump
    times that (Eq. 3.10): exact for planes, 1e-5 relative."""
    box = box_program(BOX_W, BOX_S)
    img = box.render(BOX_W, BOX_W, backend="numpy", dtype=np.float64)
    gmap = gradient_map(box, {}, "h", (BOX_W, BOX_W), backend="numpy")
    rows = range(24, 38)  # between the top face and the bottom corner: one interior edge
    for row in rows:
        line = img[row]
        jumps = np.nonzero((np.abs(np.diff(line)) > 0.05) & (line[:-1] > 0) & (line[1:] > 0))[0]
        assert len(jumps) == 1
        k = jumps[0]
        jump = line[k + 1] - line[k]
        window = slice(k - 2, k + 4)
        for axis, rate in ((0, -math.cos(0.6) / BOX_S), (2, math.sin(0.6) / BOX_S)):
            got = gmap[row, window, axis].sum()
            assert got == pytest.approx(-jump * rate, rel=1e-5), (row, axis)


def test_box_gradients_agree_with_supersampled_finite_differences():
    """Whole-image sums (silhouettes and interior edges) against central differences of a
    6x supersampled render with a step that moves edges by about a pixel: same sign, within
    8% for the half sizes (the FD reference itself varies by a few % with the step)."""
    box = box_program(BOX_W, BOX_S)
    g = box.vjp({}, np.ones((BOX_W, BOX_W), np.float32), method="adelta", backend="numpy")
    k = 6
    fine = box_program(BOX_W * k, BOX_S / k)
    cot = np.full((BOX_W * k, BOX_W * k), 1.0 / k**2, np.float32)
    fd = fine.vjp({}, cot, method="fd", backend="numpy", step=0.04)
    assert np.all(np.sign(g["h"]) == np.sign(fd["h"]))
    assert np.allclose(g["h"], fd["h"], rtol=0.08), (g["h"], fd["h"])
    # a rotation of an orthographic view keeps the projected area of a symmetric box nearly
    # constant: both are small against the half sizes' rates
    assert abs(float(g["yaw"]) - float(fd["yaw"])) <= 0.08 * np.abs(fd["h"]).max()


def test_unrolled_loop_differentiated_by_the_general_rules_is_an_option():
    """gradient="unrolled": Aδ through all iterations. It is finite and has the right sign on
    the sphere, but far less accurate than the primitive's rule (measured: 1.95x the exact rate
    at 40 steps, 1.6x at 64, against 1.003x)."""
    exact = 2 * math.pi * 1.0 / S**2
    implicit = sphere_program("ortho", steps=40)
    unrolled = sphere_program("ortho", steps=40, gradient="unrolled")
    gi = implicit.vjp({}, ONES, method="adelta", backend="numpy")
    gu = unrolled.vjp({}, ONES, method="adelta", backend="numpy")
    assert np.isfinite(float(gu["r"])) and float(gu["r"]) > 0
    assert abs(float(gi["r"]) / exact - 1) < abs(float(gu["r"]) / exact - 1)
    # the primitive's gradient graph does not grow with the step count; the unrolled one does
    small, big = (dx.compile_graph(sphere_program("ortho", n), "adelta") for n in (8, 32))
    small_u, big_u = (
        dx.compile_graph(sphere_program("ortho", n, "unrolled"), "adelta") for n in (8, 32)
    )
    grown = len(big.nodes) - len(small.nodes)
    grown_u = len(big_u.nodes) - len(small_u.nodes)
    assert grown < 0.2 * grown_u  # only the forward iterations are added


def test_passes_that_copy_a_graph_carry_its_loop_record():
    """with_axis_offsets (used by the §2.9 metric) rebuilds the record with the copy, so Aδ of
    the copy is the loop rule again, and the copy's record names the copy's own nodes."""
    from dirax.backends import numpy_ref
    from dirax.ir.regions import march_loops
    from dirax.transforms.adelta import adelta_transform
    from dirax.transforms.offset import with_axis_offsets

    program = sphere_program("ortho")
    shifted = with_axis_offsets(program.graph)
    inputs = {"cot:0": ONES}
    params = {"r": np.array([1.0]), "c": np.array([0.1, -0.05, 0.0])}
    plain = numpy_ref.evaluate(adelta_transform(program.graph), (W, W), params, inputs).sums
    moved = numpy_ref.evaluate(
        adelta_transform(shifted), (W, W), {**params, "__offset": np.zeros(2)}, inputs
    ).sums
    assert np.allclose(plain, moved[: len(plain)], rtol=1e-6)  # then the offset components

    (loop,), (old,) = march_loops(shifted), march_loops(program.graph)
    own = {n.id: n for n in shifted.nodes}
    assert any(own.get(u.id) is u for u in loop.outputs)  # the loop the program reads
    assert not any(u is v for u, v in zip(loop.nodes(), old.nodes(), strict=True))


# --- edges that are not there: misses, constant loop outputs ------------------------------------

WM, SM = 32, 0.08


def _orthographic(x, y):
    return dx.vec3((x - WM / 2) * SM, (WM / 2 - y) * SM, -3.0), dx.vec3(0.0, 0.0, 1.0)


def test_two_misses_with_different_decisions_are_no_edge():
    """Missing rays take their min decision at the closest approach; where that flips between
    two misses over a varying background nothing visible moves, so no density (AD gives 0)."""

    @dx.program(params={"r": dx.param(0.5)})
    def two(x, y, p):
        o, d = _orthographic(x, y)

        def sdf(q):
            a = dx.length(q - dx.vec3(-0.7, 0.3, 0.0)) - p.r
            return dx.min(a, dx.length(q - dx.vec3(0.8, -0.2, 0.5)) - 0.4)

        h = dx.raymarch(sdf, o, d, steps=40, t_max=10.0)
        return dx.select(h.hit, 1.0, 0.02 * x + 0.01 * y)

    from scipy.ndimage import binary_dilation

    hit = two.render(WM, WM, backend="numpy", dtype=np.float64) >= 0.999
    far = ~binary_dilation(hit, iterations=3)
    density = gradient_map(two, {}, "r", (WM, WM), method="adelta", backend="numpy")
    density = np.asarray(density).reshape(WM, WM)
    assert hit.any() and far.any()
    assert np.count_nonzero(density[far]) == 0
    assert density[~far].sum() > 0  # the silhouettes still get their rate


def test_a_constant_normal_component_does_not_tie_the_program_to_the_loop():
    """A cylinder's SDF gradient has a constant z component (CONST 0.0, shared by hash-consing
    with the rest of the program); a channel that never reads the loop gets no r gradient."""

    @dx.program(params={"r": dx.param(0.7), "e": dx.param(0.3)})
    def cylinder(x, y, p):
        o, d = _orthographic(x, y)
        h = dx.raymarch(lambda q: dx.length(dx.vec2(q.x, q.z)) - p.r, o, d, steps=32, t_max=10.0)
        overlay = dx.select((x - WM / 2) * SM > p.e, 0.25, 0.0)
        return dx.vec2(dx.select(h.hit, 1.0, 0.0), 0.5 * (x * SM) ** 2 + overlay)

    cot = np.zeros((WM, WM, 2), np.float32)
    cot[..., 1] = 1.0  # only the channel without the loop
    grads = cylinder.vjp({}, cot, method="adelta", backend="numpy")
    assert float(np.ravel(grads["r"])[0]) == 0.0
    assert float(np.ravel(grads["e"])[0]) != 0.0  # its own edge still has a gradient


def test_jax_gradient_matches_the_numpy_reference():
    """Fitting runs the loop rule on JAX (float32): the same gradients as the NumPy reference
    (the NaN case on JAX is in tests/errors/test_errors_raymarch.py)."""
    program = sphere_program("ortho", steps=40)
    params = {"r": 0.9, "c": (0.07, -0.03, 0.1)}
    ref = program.vjp(params, ONES, method="adelta", backend="numpy")
    got = program.vjp(params, ONES, method="adelta", backend="jax")
    for name in ref:
        np.testing.assert_allclose(got[name], ref[name], rtol=2e-3, atol=2e-3 * abs(ref["r"]))
