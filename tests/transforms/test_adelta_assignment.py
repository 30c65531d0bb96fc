"""Root-weighted assignment (transforms.adelta.assignment): each edge's jump in the pixels the
edge crosses, against the exact edge length per pixel; the image sum as the averaging's; NumPy
and JAX agreeing on every density, pixels with several edges included."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import dirax as dx
from dirax.compile import ALL_FIELDS, CompileOptions, evaluate
from dirax.transforms.adelta import AdeltaOptions

W, H = 24, 20
ANGLE = 0.3


@dx.program(params={"t": dx.param(11.3)}, axes=("x", "y"))
def slanted(x, y, p):
    """1 on the side of the line x cos(a) + y sin(a) = t that holds the origin."""
    return dx.select(x * np.cos(ANGLE) + y * np.sin(ANGLE) < p.t, 1.0, 0.0)


@dx.program(
    params={"x0": dx.param(5.3), "x1": dx.param(17.6), "y0": dx.param(4.2), "y1": dx.param(15.7)},
    axes=("x", "y"),
)
def rect(x, y, p):
    inside = (x > p.x0) & (x < p.x1) & (y > p.y0) & (y < p.y1)
    return dx.select(inside, 1.0, 0.0)


def line_lengths(normal, offset, w, h):
    """Per pixel box [i, i+1] x [j, j+1], the length of the line <normal, q> = offset in it."""
    nx, ny = normal
    tangent = np.array([-ny, nx])
    origin = np.array(normal) * offset
    out = np.zeros((h, w))
    for j in range(h):
        for i in range(w):
            lo, hi = -np.inf, np.inf
            for k, (a, b) in enumerate(((i, i + 1), (j, j + 1))):
                if abs(tangent[k]) < 1e-15:
                    if not a <= origin[k] <= b:
                        lo, hi = 1.0, 0.0
                    continue
                u = sorted(((a - origin[k]) / tangent[k], (b - origin[k]) / tangent[k]))
                lo, hi = max(lo, u[0]), min(hi, u[1])
            out[j, i] = max(hi - lo, 0.0)
    return out


def test_root_puts_a_slanted_edge_in_the_pixels_it_crosses():
    # d/dt of a pixel's covered area = the length of the edge inside it (|v_n| = 1)
    ref = line_lengths((np.cos(ANGLE), np.sin(ANGLE)), 11.3, W, H)
    root = slanted.gradient_map({}, "t", W, H, backend="numpy", assignment="root")
    average = slanted.gradient_map({}, "t", W, H, backend="numpy", assignment="average")
    # a straight edge: exact per pixel (to the float32 rounding of gradient_map)
    np.testing.assert_allclose(root, ref, atol=1e-5)
    assert np.abs(average - ref).sum() / ref.sum() > 0.3  # the averaging smears it
    # the image sum is the averaging's
    assert root.sum() == pytest.approx(average.sum(), rel=1e-6)


def test_root_puts_a_rectangle_edge_in_the_column_that_holds_it():
    # d/dx0: minus the length of the left edge in each pixel; corner rows aside (one sample
    # per pixel sees a corner row's edge whole or not at all), the map is the exact one
    gmap = rect.gradient_map({}, "x0", W, H, backend="numpy", assignment="root")
    ref = np.zeros((H, W))
    rows = np.arange(H)
    overlap = np.clip(np.minimum(rows + 1, 15.7) - np.maximum(rows, 4.2), 0.0, 1.0)
    ref[:, 5] = -overlap
    inner = slice(5, 15)  # rows whose centre sees the edge and that hold no corner
    np.testing.assert_allclose(gmap[inner], ref[inner], atol=1e-6)
    assert np.all(gmap[:, [4, 6]] == 0.0)  # nothing in the columns beside the edge
    average = rect.gradient_map({}, "x0", W, H, backend="numpy", assignment="average")
    np.testing.assert_allclose(average[inner, 4:6], -0.5, atol=1e-6)  # half in column 4
    # the same mass away from the corners; at a corner pixel (it keeps the y axis, for the
    # top edge) the averaging loses its half of the left edge, root keeps it: root's sum is
    # the sampled image's, -1 per row whose centre lies inside (rows 4..15)
    assert gmap[inner].sum() == pytest.approx(average[inner].sum(), rel=1e-6)
    assert gmap.sum() == pytest.approx(-12.0, rel=1e-6)
    assert average.sum() == pytest.approx(-11.0, rel=1e-6)


@dx.program(
    params={"r": dx.param(6.1), "stroke": dx.param(1.3), "bar": dx.param(11.6)},
    axes=("x", "y"),
)
def crowded(x, y, p):
    """A thin ring crossed by a thin bar: pixels with two and more edges."""
    dist = dx.length(dx.vec2(x - 12.2, y - 9.7))
    ring = (dist < p.r + p.stroke * 0.5) & (dist > p.r - p.stroke * 0.5)
    bar = (x > p.bar) & (x < p.bar + 1.4)
    return dx.select(bar, dx.select(ring, 0.5, 0.9), dx.select(ring, 1.0, 0.2))


def test_numpy_and_jax_agree_on_every_output_and_density():
    options = CompileOptions(
        transform="adelta",
        adelta=AdeltaOptions(assignment="root"),
        fields=ALL_FIELDS,
        shape=(W, H),
    )
    rng = np.random.default_rng(3)
    cot = {"cot:0": rng.normal(size=(H, W))}
    values = {p.name: np.asarray(p.default, np.float64) for p in crowded.params}
    numpy_options = replace(options, backend="numpy")
    ref = evaluate(crowded, numpy_options, values, cot, dtype=np.float64)
    got = evaluate(crowded, options, values, cot)
    assert len(ref.fields) == len(got.fields) == 3
    for want, have in zip(ref.fields, got.fields, strict=True):
        scale = np.abs(want).max()
        assert scale > 0.1  # every parameter moves an edge
        np.testing.assert_allclose(np.asarray(have), want, atol=2e-4 * scale)
    np.testing.assert_allclose(np.asarray(got.sums), ref.sums, rtol=1e-4, atol=1e-4)


def test_unknown_assignment_is_refused():
    with pytest.raises(ValueError, match="'average' or 'root'"):
        AdeltaOptions(assignment="nearest")
    with pytest.raises(dx.GradientError, match="assignment must be one of"):
        slanted.gradient_map({}, "t", W, H, assignment="nearest")


def test_a_fit_with_an_unknown_assignment_is_refused():
    from dirax.errors import FitError
    from dirax.optimize.fit import FitConfig

    with pytest.raises(FitError, match="assignment must be one of"):
        FitConfig(size=(8, 8), assignment="nearest").validate()
