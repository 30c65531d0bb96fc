"""The 5-ring variant: 40 parameters, the same logo as olympic_rings at its defaults (whose five
extra rings are off-image), both backends alike, and shared init ranges."""

from __future__ import annotations

import numpy as np
import pytest

from dirax.shaders.olympic_rings import olympic_rings
from dirax.shaders.olympic_rings_5 import olympic_rings_5


def test_five_rings_forty_parameters():
    assert olympic_rings_5.name == "olympic_rings_5"
    assert len(olympic_rings_5.params) == 25
    assert sum(p.size for p in olympic_rings_5.params) == 40
    assert olympic_rings_5.components == tuple(f"ring{i}" for i in range(5))
    assert olympic_rings_5.default_size == (960, 640)
    assert olympic_rings_5.__doc__ and "Five" in olympic_rings_5.__doc__
    for i in range(5):
        for suffix in ("center", "radius", "ratio", "tilt", "color"):
            name = f"ring{i}_{suffix}"
            assert olympic_rings_5.defaults[name] == olympic_rings.defaults[name]


def test_same_graph_as_olympic_rings_without_its_spare_rings():
    spare = [f"ring{i}" for i in range(5, 10)]
    assert len(olympic_rings_5.graph.nodes) == len(olympic_rings.without(spare).graph.nodes)


def test_renders_the_logo_like_olympic_rings():
    five = olympic_rings_5.render(960, 640)
    ten = olympic_rings.render(960, 640)
    np.testing.assert_array_equal(five, ten)


@pytest.mark.filterwarnings("ignore::dirax.ParamRangeWarning")  # geometry scaled by 0.1
def test_numpy_and_jax_agree_at_a_small_size():
    scaled = {
        k: np.asarray(v) * 0.1
        for k, v in olympic_rings_5.defaults.items()
        if k.endswith(("_center", "_radius"))
    }
    ref = olympic_rings_5.render(96, 64, scaled, backend="numpy")
    out = olympic_rings_5.render(96, 64, scaled, backend="jax")
    np.testing.assert_allclose(out, ref, atol=1e-4)
    assert len(np.unique(ref.reshape(-1, 3), axis=0)) == 6  # white + five ring colours


@pytest.mark.parametrize("program", [olympic_rings, olympic_rings_5], ids=lambda p: p.name)
def test_init_ranges_cover_every_parameter(program):
    ranges = program.init_ranges
    assert set(ranges) == {p.name for p in program.params}
    for spec in program.params:
        lo, hi = ranges[spec.name]
        lo, hi = np.atleast_1d(lo), np.atleast_1d(hi)
        assert lo.shape == hi.shape == (spec.size,), spec.name
        assert np.all(lo < hi), spec.name
    assert ranges["ring0_center"] == ((192.0, 128.0), (768.0, 512.0))  # middle 60% of 960x640
    assert ranges["ring0_ratio"] == (0.4, 0.9)
    assert ranges["ring0_color"] == ((0.0,) * 3, (1.0,) * 3)
