"""Aδ against analytic invariants, no reference code needed (spec ch2-3 §13 T7).

Summing d pixel / d param over the image gives the derivative of the shape's area times its
colour: a disk's radius 2*pi*r*c, a translation 0, a rectangle's width height*c. Random
sub-pixel placements; tolerances as the spec measured them.
"""

from __future__ import annotations

import numpy as np
import pytest

from dirax.shaders import circle, rectangle, ring

SIZE = 128
COLOR = (1.0, 0.5, 0.25)
C = sum(COLOR)  # the invariant is checked on the sum of the three channels
ONES = np.ones((SIZE, SIZE, 3), dtype=np.float32)


def grads(program, params):
    return program.vjp({**params, "color": COLOR}, ONES, method="adelta")


@pytest.mark.parametrize("r, tol", [(10.0, 0.05), (20.0, 0.02), (40.0, 0.02)])
def test_disk_radius_and_translation(r, tol):
    rng = np.random.default_rng(int(r))
    errors, shifts = [], []
    for _ in range(20):
        cx, cy = rng.uniform(50, 78, size=2)
        radius = r + rng.uniform(-0.5, 0.5)
        g = grads(circle, {"cx": cx, "cy": cy, "r": radius})
        errors.append(float(g["r"]) / (2 * np.pi * radius * C) - 1)
        shifts += [float(g["cx"]), float(g["cy"])]
    errors = np.array(errors)
    assert np.abs(errors).max() <= tol, np.abs(errors).max()
    assert abs(errors.mean()) <= 0.005  # no bias: per-placement errors average out
    assert np.abs(shifts).max() <= 2 * C
    assert abs(np.mean(shifts)) <= 0.2 * C


def test_ring_radius_and_stroke():
    """Area 2*pi*r*s: d/dr = 2*pi*s*c and d/dstroke = 2*pi*r*c (abs() makes both edges one
    clause, so this also checks the secant-free C0 path)."""
    rng = np.random.default_rng(3)
    for _ in range(10):
        r, s = rng.uniform(25, 40), rng.uniform(6, 12)
        cx, cy = rng.uniform(55, 73, size=2)
        g = grads(ring, {"cx": cx, "cy": cy, "r": r, "stroke": s})
        assert float(g["r"]) == pytest.approx(2 * np.pi * s * C, rel=0.04)
        assert float(g["stroke"]) == pytest.approx(2 * np.pi * r * C, rel=0.02)
        assert abs(float(g["cx"])) <= 2 * C and abs(float(g["cy"])) <= 2 * C


def test_axis_aligned_rectangle_is_exact_to_a_row():
    rng = np.random.default_rng(5)
    for _ in range(10):
        w, h = float(rng.integers(30, 60)), float(rng.integers(30, 60))
        cx, cy = rng.uniform(50, 70), rng.uniform(90, 100)
        g = grads(rectangle, {"cx": cx, "cy": cy, "width": w, "height": h, "angle": 0.0})
        assert abs(float(g["width"]) - h * C) <= 1.0 * C
        assert abs(float(g["height"]) - w * C) <= 1.0 * C
        assert abs(float(g["cx"])) <= 1e-3 and abs(float(g["cy"])) <= 1e-3


def test_rotated_rectangle_width_and_angle():
    rng = np.random.default_rng(7)
    rel, turns = [], []
    for _ in range(40):
        w, h = rng.uniform(40, 60), rng.uniform(40, 60)
        angle = rng.uniform(0.1, 1.4)
        cx, cy = rng.uniform(60, 68), rng.uniform(88, 96)
        g = grads(rectangle, {"cx": cx, "cy": cy, "width": w, "height": h, "angle": angle})
        rel.append(float(g["width"]) / (h * C) - 1)
        turns.append(float(g["angle"]) / ((w * w / 2 + h * h) * C))
    rel, turns = np.array(rel), np.array(turns)
    assert np.abs(rel).max() <= 0.05, np.abs(rel).max()
    assert abs(rel.mean()) <= 0.02
    assert np.abs(turns).max() <= 0.1 and abs(turns.mean()) <= 0.02


def test_colour_gradient_counts_covered_pixels():
    img = circle.render(SIZE, SIZE, {"cx": 64.3, "cy": 60.1, "r": 25.2, "color": COLOR})
    g = grads(circle, {"cx": 64.3, "cy": 60.1, "r": 25.2})
    covered = float((img[..., 0] > 0).sum())
    np.testing.assert_allclose(g["color"], [covered] * 3)
