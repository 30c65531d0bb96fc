"""The ray-marched hit test at the silhouette (issue 21): a sphere covers exactly the pixel
centres inside its outline, and the outline sits within 1e-3 px of the true one."""

from __future__ import annotations

import numpy as np
import pytest

import dirax as dx

SCAN = 1e-4  # px between the rays of `scan` (across the silhouette)
SCAN_W = 400


@dx.program(params={"r": dx.param(30.0)}, axes=("x", "y"))
def scan(x, y, p):
    """Orthographic rays (1 world unit per px) at distance r + (x - 200) SCAN from the axis of
    a radius-r sphere, each row at another angle: the hits are the rays with x < 200."""
    angle = y * 0.37
    rho = p.r + (x - SCAN_W / 2) * SCAN
    o = dx.vec3(rho * dx.cos(angle), rho * dx.sin(angle), -100.0)
    h = dx.raymarch(lambda q: dx.length(q) - p.r, o, dx.vec3(0.0, 0.0, 1.0), t_max=200.0)
    return dx.select(h.hit, 1.0, 0.0)


@dx.program(params={"cx": dx.param(40.3), "cy": dx.param(39.8)}, axes=("x", "y"))
def sphere(x, y, p):
    o = dx.vec3(x - p.cx, y - p.cy, -100.0)
    h = dx.raymarch(lambda q: dx.length(q) - 30.0, o, dx.vec3(0.0, 0.0, 1.0), t_max=200.0)
    return dx.select(h.hit, 1.0, 0.0)


@pytest.mark.parametrize("backend", ["numpy", "jax"])
def test_the_silhouette_is_within_a_thousandth_of_a_pixel(backend):
    img = np.asarray(scan.render(SCAN_W, 6, backend=backend))
    # per row, the rays that hit are the first ones; the last one lies within 1e-3 px
    hits = img.sum(axis=1)
    assert np.all(img[:, : int(hits.min())] == 1.0) and np.all(img.sum(axis=1) == hits)
    error_px = (hits - SCAN_W / 2) * SCAN
    assert np.all(np.abs(error_px) <= 1e-3), error_px


@pytest.mark.parametrize(("cx", "cy"), [(40.0, 40.0), (40.3, 39.8)])
def test_a_radius_30_sphere_covers_the_pixel_centres_inside_it(cx, cy):
    img = np.asarray(sphere.render(80, 80, params={"cx": cx, "cy": cy}, backend="numpy"))
    centres = np.arange(80) + 0.5
    px, py = np.meshgrid(centres, centres)
    inside = (px - cx) ** 2 + (py - cy) ** 2 < 30.0**2
    assert int(img.sum()) == int(inside.sum())
    np.testing.assert_array_equal(img > 0.5, inside)
