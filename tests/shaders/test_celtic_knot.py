"""The `celtic_knot` shader: 42 parameters, a black-and-white image that both backends agree
on, neighbouring rings that really interlace, every parameter Dirac, a finite Aδ gradient, and
a target script that draws a knot of the same layout."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PIL import Image, ImageFilter

import dirax as dx
from dirax.shaders.celtic_knot import LAYOUT, N_RINGS, celtic_knot
from tests.examples.scripts import TARGETS, load_script

SIZE = (640, 640)


@pytest.fixture(scope="module")
def knot() -> np.ndarray:
    return celtic_knot.render(*SIZE, backend="numpy")


def _load_script(name: str):
    return load_script(TARGETS / f"{name}.py")


def test_parameters_and_ranges():
    assert sum(p.size for p in celtic_knot.params) == 42
    names = [p.name for p in celtic_knot.params]
    assert names[:2] == ["stroke", "edge"]
    for i in range(N_RINGS):
        assert {f"ring{i}_center", f"ring{i}_radius", f"ring{i}_tilt"} <= set(names)
    for p in celtic_knot.params:
        assert all(lo <= d <= hi for lo, d, hi in zip(p.lo, p.default, p.hi, strict=True))
    # widths are squares of the parameters: w spans [4, 60] px, e spans [1, 15] px
    stroke, edge = celtic_knot.params[0], celtic_knot.params[1]
    assert stroke.lo[0] ** 2 == pytest.approx(4) and stroke.hi[0] ** 2 == pytest.approx(60)
    assert edge.lo[0] ** 2 == pytest.approx(1) and edge.hi[0] ** 2 == pytest.approx(15)
    assert celtic_knot.default_size == SIZE


def test_init_ranges_lie_inside_the_declared_ranges():
    by_name = {p.name: p for p in celtic_knot.params}
    assert set(celtic_knot.init_ranges) == set(by_name)
    for name, (lo, hi) in celtic_knot.init_ranges.items():
        lo, hi = np.atleast_1d(lo), np.atleast_1d(hi)
        assert lo.shape == hi.shape == (by_name[name].size,), name
        assert np.all(lo < hi), name
    # centres start in the middle of the image
    assert celtic_knot.init_ranges["ring0_center"] == ((128.0, 128.0), (512.0, 512.0))


def test_image_is_black_and_white_grey(knot):
    assert knot.shape == (*SIZE[::-1], 3)
    np.testing.assert_array_equal(knot[..., 0], knot[..., 1])
    np.testing.assert_array_equal(knot[..., 0], knot[..., 2])
    assert set(np.unique(knot).tolist()) == {0.0, 1.0}
    assert 0.03 < np.mean(knot[..., 0] == 0.0) < 0.3  # outlines, not filled disks
    np.testing.assert_array_equal(knot[0, 0], [1.0, 1.0, 1.0])  # white background


def test_numpy_and_jax_agree(knot):
    out = celtic_knot.render(*SIZE, backend="jax")
    # float32 on both; pixels exactly on a jump may round differently
    assert np.mean(np.abs(out - knot) > 1e-4) < 1e-4


def _crossings(c0, c1, r0, r1):
    """The two points where circles (c0, r0) and (c1, r1) cross."""
    c0, c1 = np.asarray(c0, dtype=float), np.asarray(c1, dtype=float)
    d = np.linalg.norm(c1 - c0)
    a = (r0 * r0 - r1 * r1 + d * d) / (2 * d)
    h = math.sqrt(r0 * r0 - a * a)
    base = c0 + a * (c1 - c0) / d
    normal = np.array([-(c1 - c0)[1], (c1 - c0)[0]]) / d
    return base + h * normal, base - h * normal


def _on_top(image, top, bottom, near) -> bool:
    """Whether ring `top` covers ring `bottom` at their crossing nearest `near`: on top's
    middle line, where bottom's black border would run, the pixel is white."""
    d = celtic_knot.defaults
    border = d["stroke"] ** 2 / 2 - d["edge"] ** 2 / 2  # the middle of a black border
    points = _crossings(
        d[f"ring{top}_center"], d[f"ring{bottom}_center"], d[f"ring{top}_radius"],
        d[f"ring{bottom}_radius"] + border,
    )  # fmt: skip
    x, y = min(points, key=lambda q: np.linalg.norm(q - near))
    return bool(image[int(y), int(x), 0] == 1.0)


def test_neighbouring_rings_interlace(knot):
    """Each ring of the necklace is over its neighbour at one crossing and under it at the
    other; and the knot is not a stack: some ring is over at its outer crossing, another
    under."""
    d = celtic_knot.defaults
    n = sum(1 for c, _, _ in LAYOUT if 0 <= c[0] < SIZE[0] and 0 <= c[1] < SIZE[1])
    assert n == 8
    outer_over = []
    for k in range(n):
        m = (k + 1) % n
        points = _crossings(d[f"ring{k}_center"], d[f"ring{m}_center"], 105.0, 105.0)
        outer, inner = sorted(points, key=lambda q: -np.linalg.norm(q - 320.0))
        for point in (outer, inner):
            k_over, m_over = _on_top(knot, k, m, point), _on_top(knot, m, k, point)
            assert k_over != m_over, (k, m, point)
        k_outer, k_inner = _on_top(knot, k, m, outer), _on_top(knot, k, m, inner)
        assert k_outer != k_inner, (k, m)  # linked: over once, under once
        outer_over.append(k_outer)
    assert any(outer_over) and not all(outer_over)


def test_hidden_rings_are_outside_the_image(knot):
    far = {f"ring{i}_center": (-5000.0, -5000.0) for i in (8, 9)}
    with pytest.warns(dx.ParamRangeWarning):
        without = celtic_knot.render(*SIZE, far, backend="numpy")
    np.testing.assert_array_equal(knot, without)


def test_every_parameter_is_dirac():
    info = celtic_knot.info()
    for p in info["params"]:
        size = p["shape"][0] if p["shape"] else 1
        assert p["dirac"] == list(range(size)), p["name"]
    assert not any(info["output_continuous"])


def _quarter_size_params() -> dict:
    """The default layout scaled to 160x160 (stroke and edge scale with their square root)."""
    out = {}
    for key, value in celtic_knot.defaults.items():
        if key.endswith(("_center", "_radius")):
            out[key] = np.asarray(value) * 0.25
        elif key in ("stroke", "edge"):
            out[key] = value * 0.5
    return out


@pytest.mark.filterwarnings("ignore::dirax.ParamRangeWarning")  # scaled centres leave ranges
def test_adelta_gradient_is_finite_and_sees_the_geometry():
    params = _quarter_size_params()
    cotangent = np.random.default_rng(0).normal(size=(160, 160, 3))
    grads = celtic_knot.vjp(params, cotangent, method="adelta", backend="numpy")
    assert set(grads) == {p.name for p in celtic_knot.params}
    for name, g in grads.items():
        assert np.all(np.isfinite(g)), name
    for name in ("stroke", "edge", "ring2_radius", "ring2_center"):
        assert np.any(np.abs(grads[name]) > 1e-3), name
    # hidden rings: nothing of them on the image, so no gradient
    np.testing.assert_array_equal(grads["ring8_center"], [0.0, 0.0])


def _blurred(grey: np.ndarray) -> np.ndarray:
    image = Image.fromarray(np.round(grey * 255).astype(np.uint8))
    return np.asarray(image.filter(ImageFilter.GaussianBlur(6)), dtype=np.float64)


def test_target_script_draws_a_similar_knot(tmp_path, knot):
    script = TARGETS / "draw_celtic_knot.py"
    source = script.read_text()
    assert "import dirax" not in source and "from dirax" not in source
    out = _load_script("draw_celtic_knot").main(["--out", str(tmp_path / "knot.png")])
    with Image.open(out) as im:
        assert (im.mode, im.size) == ("RGB", SIZE)
        target = np.asarray(im, dtype=np.float64) / 255.0
    with Image.open(TARGETS / "celtic_knot.png") as im:
        np.testing.assert_array_equal(np.asarray(im, dtype=np.float64) / 255.0, target)
    np.testing.assert_array_equal(target[..., 0], target[..., 2])  # grey
    # the same layout, blurred: the outlines are close but not on the same pixels
    a, b = _blurred(knot[..., 0]), _blurred(target[..., 0])
    assert np.corrcoef(a.ravel(), b.ravel())[0, 1] > 0.75
    assert np.mean(np.abs(knot - target) > 0.5) > 0.02  # not the shader's own image
