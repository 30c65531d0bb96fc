"""The `tf_raycast` shader: 31 parameters, both backends agree, the boxes stay tied together,
axis-aligned views (a T from the front, an F from the side) render without NaN/Inf, the
geometry, camera and light are Dirac and the colours are not, the Aδ gradient is finite, and a
target script draws a logo of the same layout."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PIL import Image

from dirax.shaders.tf_raycast import CAM_ORIGIN, tf_raycast
from tests.examples.scripts import TARGETS, load_script

SIZE = (640, 640)
FRONT = {"cam_angles": (0.0, 0.0, 0.0), "cam_origin": (0.0, 0.1, -10.0)}  # rays along +z
SIDE = {"cam_angles": (-math.pi / 2, 0.0, 0.0), "cam_origin": (10.0, 0.1, 1.0)}  # along -x


@pytest.fixture(scope="module")
def logo() -> np.ndarray:
    return tf_raycast.render(*SIZE, backend="numpy")


def _load_script(name: str):
    return load_script(TARGETS / f"{name}.py")


def _hit(image: np.ndarray) -> np.ndarray:
    return np.any(image < 0.999, axis=-1)


def test_parameters_and_init_ranges():
    sizes = {p.name: p.size for p in tf_raycast.params}
    assert sum(sizes.values()) == 31
    assert sizes == {
        "scale": 2, "cam_origin": 3, "cam_angles": 3, "ambient": 3, "diffuse": 3,
        "light_angles": 2, "box0_center": 3, "box0_half": 3, "box1_half": 2, "box1_dz": 1,
        "box2_half": 3, "box3_half": 2, "box3_dy": 1,
    }  # fmt: skip
    by_name = {p.name: p for p in tf_raycast.params}
    for p in tf_raycast.params:
        assert all(lo <= d <= hi for lo, d, hi in zip(p.lo, p.default, p.hi, strict=True))
    assert set(tf_raycast.init_ranges) == set(by_name)
    for name, (lo, hi) in tf_raycast.init_ranges.items():
        spec = by_name[name]
        lo, hi = np.atleast_1d(lo), np.atleast_1d(hi)
        assert lo.shape == hi.shape == (spec.size,), name
        assert np.all(lo < hi) and np.all(lo >= spec.lo) and np.all(hi <= spec.hi), name
    assert tf_raycast.default_size == SIZE


def test_default_is_an_orange_logo_on_white(logo):
    assert logo.shape == (*SIZE[::-1], 3)
    np.testing.assert_allclose(logo[0, 0], [1.0, 1.0, 1.0])
    assert 0.15 < np.mean(_hit(logo)) < 0.5
    # three visible orientations (front, right side, top), each a flat colour
    colors = np.unique(logo[_hit(logo)].round(5), axis=0)
    assert len(colors) == 3
    assert np.all(colors[:, 0] > colors[:, 1]) and np.all(colors[:, 1] > colors[:, 2])  # orange


def test_numpy_and_jax_agree(logo):
    out = tf_raycast.render(*SIZE, backend="jax")
    differ = np.abs(out - logo).max(axis=-1) > 1e-3
    assert np.mean(differ) < 1e-4  # at most pixels exactly on an edge


def test_all_boxes_follow_box0():
    """Moving box 0 and the camera by the same vector leaves the image unchanged."""
    shift = np.array([0.3, -0.2, 0.5])
    d = tf_raycast.defaults
    moved = {
        "box0_center": np.asarray(d["box0_center"]) + shift,
        "cam_origin": np.asarray(CAM_ORIGIN) + shift,
    }
    base = tf_raycast.render(160, 160, backend="numpy", dtype=np.float64)
    out = tf_raycast.render(160, 160, moved, backend="numpy", dtype=np.float64)
    assert np.mean(np.abs(out - base).max(axis=-1) > 1e-6) < 1e-3


def _letter_rows(hit: np.ndarray) -> list[int]:
    """The number of separate runs of hit pixels along each row that has any."""
    rows = []
    for row in hit:
        if row.any():
            rows.append(int(np.sum(np.diff(row.astype(int)) == 1) + row[0]))
    return rows


def test_axis_aligned_views_are_finite_and_show_the_letters():
    """From the front (direction exactly +z) a T in one flat colour; from the +x side
    (direction -x, its z component ~6e-17) an F. check=True fails on NaN/Inf."""
    front = tf_raycast.render(*SIZE, FRONT, backend="numpy", check=True)
    side = tf_raycast.render(*SIZE, SIDE, backend="numpy", check=True)
    d = tf_raycast.defaults
    light_az, light_el = d["light_angles"]
    lambert = math.cos(light_el) * math.cos(light_az)  # <(0, 0, -1), light>
    face = np.asarray(d["ambient"]) + np.asarray(d["diffuse"]) * max(lambert, 0.0)
    np.testing.assert_allclose(np.unique(front[_hit(front)], axis=0), [face], atol=1e-5)
    # T: one run per row (bar, then stem); F: one run (spine) or one (a bar joins it)
    t_rows, f_rows = _letter_rows(_hit(front)), _letter_rows(_hit(side))
    assert set(t_rows) == {1} and set(f_rows) == {1}
    widths = [int(r.sum()) for r in _hit(front) if r.any()]
    assert widths[0] > 3 * widths[-1]  # the bar is much wider than the stem
    side_widths = [int(r.sum()) for r in _hit(side) if r.any()]
    assert len(set(side_widths)) == 3  # top bar, middle bar, bare spine


def test_dirac_parameters_are_geometry_camera_and_light():
    info = tf_raycast.info()
    dirac = {p["name"]: p["dirac"] for p in info["params"]}
    assert dirac.pop("ambient") == [] and dirac.pop("diffuse") == []
    for p in info["params"]:
        if p["name"] in dirac:
            size = p["shape"][0] if p["shape"] else 1
            assert dirac[p["name"]] == list(range(size)), p["name"]


def test_adelta_gradient_is_finite():
    """At the defaults and full size (about 0.4 s on NumPy)."""
    params = {}
    cotangent = np.random.default_rng(0).normal(size=(*SIZE[::-1], 3))
    grads = tf_raycast.vjp(params, cotangent, method="adelta", backend="numpy")
    for name, g in grads.items():
        assert np.all(np.isfinite(g)), name
    for name in ("box0_half", "box1_half", "box2_half", "cam_angles", "light_angles", "ambient"):
        assert np.any(np.abs(grads[name]) > 1e-3), name
    # the translation symmetry of the ties: box 0 and the camera pull oppositely
    np.testing.assert_allclose(grads["box0_center"], -grads["cam_origin"], rtol=1e-4, atol=1e-3)


def test_target_script_draws_a_similar_logo(tmp_path, logo):
    script = TARGETS / "draw_tf_logo.py"
    source = script.read_text()
    assert "import dirax" not in source and "from dirax" not in source
    out = _load_script("draw_tf_logo").main(["--out", str(tmp_path / "tf.png")])
    with Image.open(out) as im:
        assert (im.mode, im.size) == ("RGB", SIZE)
        target = np.asarray(im, dtype=np.float64) / 255.0
    with Image.open(TARGETS / "tf_logo.png") as im:
        np.testing.assert_array_equal(np.asarray(im, dtype=np.float64) / 255.0, target)
    np.testing.assert_allclose(target[0, 0], [1.0, 1.0, 1.0])
    a, b = _hit(logo), np.any(target < 0.98, axis=-1)
    iou = np.sum(a & b) / np.sum(a | b)
    assert 0.8 < iou < 0.99  # the same layout, not the same picture
