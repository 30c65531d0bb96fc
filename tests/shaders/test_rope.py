"""The `rope` shaders: the layout of `make_rope`, a rope that passes over or under itself as
its depth says, joints without an edge band across the rope, NumPy and JAX agreeing, and a
finite Aδ gradient that sees the geometry (checked against finite differences of a
supersampled picture)."""

from __future__ import annotations

import numpy as np
import pytest

import dirax as dx
from dirax.optimize.space import resampled
from dirax.shaders.rope import EDGE_COLOR, SIZE, depth_names, make_rope, names, rope

FILL = np.asarray((0.86, 0.55, 0.22))
# seg 0 runs right along y = 240, seg 1 turns up and back, seg 2 comes down across seg 0
CROSSING = {
    "rope0_p0": (60.0, 240.0),
    "rope0_c0": (160.0, 240.0),
    "rope0_p1": (260.0, 240.0),
    "rope0_c1": (380.0, 180.0),
    "rope0_p2": (220.0, 100.0),
    "rope0_c2": (150.0, 200.0),
    "rope0_p3": (160.0, 420.0),
    "rope0_color": tuple(FILL),
}


def _bezier(a, c, b, t):
    a, c, b = (np.asarray(v, dtype=float) for v in (a, c, b))
    return (1 - t) ** 2 * a + 2 * t * (1 - t) * c + t * t * b


def _depths(program, seg2):
    """Depth 0 everywhere, `seg2` on segment 2 (its joints and control)."""
    out = dict.fromkeys(depth_names(program.rope_segments), 0.0)
    out |= {"rope0_z2": seg2, "rope0_zc2": seg2, "rope0_z3": seg2}
    return out


def test_layout_names_ranges_and_scales():
    program = make_rope((3, 2))
    assert program.name == "rope_3_2" and rope.name == "rope"
    assert program.default_size == SIZE == (480, 480)
    assert program.rope_segments == (3, 2) and program.components == ("rope0", "rope1")
    declared = {p.name: p for p in program.params}
    expected = {"width", "edge", "edge_color"}
    for r, n in enumerate((3, 2)):
        expected |= {name for kind in names(r, n).values() for name in kind}
    assert set(declared) == expected
    assert len(depth_names((3, 2))) == (4 + 3) + (3 + 2)
    assert set(program.init_ranges) == expected
    for name, (lo, hi) in program.init_ranges.items():
        spec = declared[name]
        lo, hi = np.broadcast_to(lo, (spec.size,)), np.broadcast_to(hi, (spec.size,))
        assert np.all(np.asarray(spec.lo) <= lo) and np.all(hi <= np.asarray(spec.hi)), name
    assert program.param_scales["rope1_p0"] == 100.0 and program.param_scales["rope0_z1"] == 1.0
    for p in program.params:
        assert all(lo <= d <= hi for lo, d, hi in zip(p.lo, p.default, p.hi, strict=True))
    with pytest.raises(dx.ParamError, match="segments"):
        make_rope(0)
    with pytest.raises(dx.ParamError, match="no rope parameter"):
        make_rope(2, defaults={"rope0_p7": (1.0, 2.0)})


def test_rope_crosses_over_or_under_as_its_depth_says():
    program = make_rope(3)
    hw = program.defaults["width"] ** 2 / 2
    e = program.defaults["edge"] ** 2
    band = 240.0 - (hw - e / 2)  # the middle of segment 0's upper edge band
    ts = np.linspace(0, 1, 2001)
    curve = _bezier(CROSSING["rope0_p2"], CROSSING["rope0_c2"], CROSSING["rope0_p3"], ts[:, None])
    x, y = curve[np.argmin(np.abs(curve[:, 1] - band))]
    assert abs(y - band) < 0.5
    pixel = (int(band), int(x))
    over = program.render(*SIZE, CROSSING | _depths(program, 1.0), backend="numpy")
    under = program.render(*SIZE, CROSSING | _depths(program, -1.0), backend="numpy")
    # segment 2 on top covers segment 0's dark edge; below it, the edge runs across it
    np.testing.assert_allclose(over[pixel], FILL, atol=1e-6)
    np.testing.assert_allclose(under[pixel], EDGE_COLOR, atol=1e-6)
    # and segment 0's own middle line shows segment 2's edge only when 2 is on top
    x0, _ = curve[np.argmin(np.abs(curve[:, 1] - 240.0))]
    beside = (240, int(x0 + hw - e / 2))
    np.testing.assert_allclose(over[beside], EDGE_COLOR, atol=1e-6)
    np.testing.assert_allclose(under[beside], FILL, atol=1e-6)


def test_joints_show_no_edge_across_the_rope_and_background_is_white():
    image = rope.render(*SIZE, backend="numpy")
    d = rope.defaults
    for k in (1, 2, 3):  # the joints, away from the crossing
        x, y = d[f"rope0_p{k}"]
        np.testing.assert_allclose(image[int(y), int(x)], d["rope0_color"], atol=1e-6)
    np.testing.assert_array_equal(image[5, 5], [1.0, 1.0, 1.0])
    empty = rope.without(["rope0"]).render(*SIZE, backend="numpy")
    np.testing.assert_array_equal(empty, np.ones_like(empty))
    colours = np.unique(np.round(image.reshape(-1, 3).astype(np.float64), 3), axis=0)
    np.testing.assert_allclose(colours, sorted([(1.0, 1.0, 1.0), EDGE_COLOR, tuple(FILL)]))


def test_numpy_and_jax_agree():
    program = make_rope((2, 1))
    a = program.render(*SIZE, backend="numpy")
    b = program.render(*SIZE, backend="jax")
    assert np.mean(np.any(np.abs(a - b) > 1e-4, axis=-1)) < 1e-3


def test_adelta_gradient_is_finite_and_matches_a_supersampled_difference():
    size, k = 96, 8
    program, fine = resampled(rope, (size, size)), resampled(rope, (size * k, size * k))
    yy, xx = np.mgrid[0:size, 0:size] / size
    cotangent = np.stack([np.sin(3 * xx + 1) + np.cos(2 * yy), np.cos(4 * yy - xx), xx * yy], -1)
    grads = program.vjp({}, cotangent, method="adelta", backend="numpy")
    assert set(grads) == {p.name for p in rope.params}
    for name, g in grads.items():
        assert np.all(np.isfinite(g)), name

    def loss(name, value):
        image = fine.render(size * k, size * k, {name: value}, backend="numpy", dtype=np.float64)
        return float(np.sum(image.reshape(size, k, size, k, 3).mean(axis=(1, 3)) * cotangent))

    d = rope.defaults
    for name, i, h in (("rope0_c2", 1, 2.0), ("rope0_p1", 1, 2.0), ("width", None, 0.1)):
        plus, minus = np.array(d[name], dtype=float), np.array(d[name], dtype=float)
        if i is None:
            plus, minus = plus + h, minus - h
        else:
            plus[i] += h
            minus[i] -= h
        fd = (loss(name, plus) - loss(name, minus)) / (2 * h)
        got = grads[name] if i is None else grads[name][i]
        assert abs(fd) > 0.1, name
        assert got == pytest.approx(fd, rel=0.35), name
