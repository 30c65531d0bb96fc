"""gradient_map and vjp share one contract across methods: shapes, and map sums = vjp."""

from __future__ import annotations

import numpy as np
import pytest

from dirax.shaders import circle

PARAMS = {"cx": 16.3, "cy": 15.8, "r": 9.2}


@pytest.mark.parametrize("method", ["adelta", "ad", "fd"])
def test_map_shapes(method):
    opts = {"step": 0.3} if method == "fd" else {}
    assert circle.gradient_map(PARAMS, "r", 32, 32, method=method, **opts).shape == (32, 32, 3)
    vec = circle.gradient_map(PARAMS, "color", 32, 32, method=method, **opts)
    assert vec.shape == (32, 32, 3, 3)


@pytest.mark.parametrize(
    ("method", "options"),
    [
        ("adelta", {"assignment": "average"}),
        ("adelta", {"assignment": "root"}),
        ("adelta", {}),  # the map's default (root) and the vjp's (average)
        ("ad", {}),
    ],
)
def test_map_sums_to_the_vjp_of_ones(method, options):
    ones = np.ones((32, 32, 3))
    g = circle.vjp(PARAMS, ones, method=method, backend="numpy", dtype="float64", **options)
    for name in ("cx", "r", "color"):
        m = circle.gradient_map(PARAMS, name, 32, 32, method=method, backend="numpy", **options)
        total = m.sum(axis=(0, 1, 2))
        if method == "adelta" and not options:
            # root and average differ where two neighbours keep different axes: a little of
            # the map's total |d/d name| (2.4% for cx here, where root's sum is the closer
            # to the exact 0 of a translation)
            np.testing.assert_allclose(total, g[name], atol=0.03 * float(np.abs(m).sum()))
        else:
            np.testing.assert_allclose(total, g[name], rtol=1e-5, atol=1e-4)


def test_spsa_averages_towards_fd():
    """SPSA's estimate of one component carries cross-talk from the others with standard
    deviation sqrt(sum of their squares / samples); it must land within 4 of those."""
    ones = np.ones((32, 32, 3))
    fd = circle.vjp(PARAMS, ones, method="fd", step=0.5)
    samples = 2000
    spsa = circle.vjp(PARAMS, ones, method="spsa", step=0.5, samples=samples, seed=3)
    others = np.concatenate([np.ravel(v) for k, v in fd.items() if k != "r"])
    sigma = np.sqrt(np.sum(others**2) / samples)
    assert abs(float(spsa["r"]) - float(fd["r"])) <= 4 * sigma
