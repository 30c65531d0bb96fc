"""`dx.smooth` antialiases the benchmark scenes: at one sample per pixel the smoothed plane is
much closer to a 16 x 16 supersampled reference than the aliased render (spec §5, the point
of the chapter), and the shaders' expression counts are near Table 5.2's."""

from __future__ import annotations

import numpy as np
import pytest

import dirax as dx
from dirax.scenes import PARALLAX, SHADER_NAMES, expression_count, scene

W, H, SS = 96, 64, 16
# Table 5.2: expressions per program fragment (base shaders; parallax mappings)
TABLE_5_2 = {
    "bricks": 192,
    "checkerboard": 103,
    "circles": 53,
    "color_circles": 164,
    "fire": 589,
    "quadratic_sine": 166,
    "zigzag": 224,
}
TABLE_5_2_PARALLAX = {"bumps": 203, "ripples": 178}


def rms(a, b) -> float:
    return float(np.sqrt(np.mean((np.clip(a, 0, 1) - np.clip(b, 0, 1)) ** 2)))


@pytest.mark.parametrize("name", ["checkerboard", "circles", "zigzag"])
def test_smoothed_plane_is_closer_to_supersampling_than_aliased(name):
    prog = scene(name, size=(W, H))
    big = scene(name, size=(W * SS, H * SS)).render(W * SS, H * SS, backend="numpy")
    truth = big.reshape(H, SS, W, SS, 3).mean(axis=(1, 3))
    aliased = prog.render(W, H, backend="numpy")
    smoothed = dx.smooth(prog).render(W, H, backend="numpy")
    err_aliased, err_smoothed = rms(aliased, truth), rms(smoothed, truth)
    print(
        f"{name}: RMS vs 16x16 supersampling, aliased {err_aliased:.4f}, "
        f"smoothed {err_smoothed:.4f}"
    )
    assert err_aliased > 0.05  # the plane does alias at this size
    assert err_smoothed < 0.7 * err_aliased


@pytest.mark.parametrize("name", SHADER_NAMES)
def test_expression_counts_are_near_table_5_2(name):
    base = expression_count(scene(name))
    assert TABLE_5_2[name] / 2 <= base <= 2 * TABLE_5_2[name], base
    for parallax in PARALLAX[1:]:
        extra = expression_count(scene(name, "plane", parallax)) - base
        expected = TABLE_5_2_PARALLAX[parallax]
        assert expected / 2 <= extra <= 2 * expected, (parallax, extra)
