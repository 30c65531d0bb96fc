"""`dirax.scenes`: the interface the tuner builds on (names, caching, sizes, the 21 planar
variants), clear errors for bad names, and every one of the 63 scenes renders finite and alike
on NumPy and JAX."""

from __future__ import annotations

import jax
import numpy as np
import pytest

import dirax as dx
from dirax.errors import ProgramLoadError
from dirax.scenes import (
    GEOMETRIES,
    PARALLAX,
    SHADER_NAMES,
    SceneError,
    planar_variants,
    scene,
)
from dirax.shaders import BUILTINS, default_size

SMALL = (48, 32)
ALL = [(n, g, p) for n in SHADER_NAMES for g in GEOMETRIES for p in PARALLAX]


def test_names_of_the_benchmark():
    assert SHADER_NAMES == (
        "bricks",
        "checkerboard",
        "circles",
        "color_circles",
        "fire",
        "quadratic_sine",
        "zigzag",
    )
    assert GEOMETRIES == ("plane", "sphere", "hyperboloid")
    assert PARALLAX == ("none", "bumps", "ripples")


def test_scene_programs_are_cached_named_and_take_time():
    prog = scene("checkerboard")
    assert isinstance(prog, dx.Program)
    assert prog is scene("checkerboard", "plane", "none")
    assert prog.name == "checkerboard"
    assert scene("checkerboard", "sphere", "ripples").name == "checkerboard.sphere.ripples"
    assert scene("fire", "plane", "bumps").name == "fire.plane.bumps"
    assert prog.axes == ("x", "y")
    assert default_size(prog) == (480, 320)
    (time,) = prog.params
    assert (time.name, time.default, time.lo, time.hi) == ("time", (0.0,), (0.0,), (1.0,))
    assert scene("checkerboard", size=SMALL) is not prog
    assert default_size(scene("checkerboard", size=SMALL)) == SMALL


def test_planar_variants_are_the_21_plane_programs():
    variants = planar_variants()
    assert len(variants) == 21
    assert {(v.shader, v.parallax) for v in variants} == {
        (n, p) for n in SHADER_NAMES for p in PARALLAX
    }
    assert all(
        v.geometry == "plane" and v is scene(v.shader, "plane", v.parallax) for v in variants
    )


def test_base_shaders_are_builtins():
    for name in SHADER_NAMES:
        assert BUILTINS[name] is scene(name)


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (("checker",), ["shader 'checker'", "checkerboard", "zigzag"]),
        (("bricks", "torus"), ["geometry 'torus'", "plane", "sphere", "hyperboloid"]),
        (("bricks", "plane", "waves"), ["parallax 'waves'", "none", "bumps", "ripples"]),
    ],
)
def test_unknown_names_list_the_choices(args, words):
    with pytest.raises(SceneError) as info:
        scene(*args)
    assert isinstance(info.value, ProgramLoadError)
    for word in words:
        assert word in str(info.value)


@pytest.mark.parametrize("size", [(0, 32), (48,), (48.0, 32), "48x32"])
def test_bad_size_is_an_error(size):
    with pytest.raises(SceneError, match="width, height"):
        scene("circles", size=size)


@pytest.mark.parametrize(("name", "geometry", "parallax"), ALL)
def test_every_scene_renders_finite_and_alike_on_numpy_and_jax(name, geometry, parallax):
    prog = scene(name, geometry, parallax, size=SMALL)
    params = {"time": 0.37}
    ref = prog.render(*SMALL, params, backend="numpy")
    assert ref.shape == (SMALL[1], SMALL[0], 3)
    assert np.isfinite(ref).all()
    assert ref.std() > 0.01  # a picture, not a flat colour
    with jax.disable_jit():  # op by op: the JAX lowering of every op, without 63 compiles
        out = prog.render(*SMALL, params, backend="jax")
    np.testing.assert_allclose(out, ref, atol=2e-3)


@pytest.mark.parametrize(
    ("name", "geometry", "parallax"),
    [
        (SHADER_NAMES[i % 7], g, p)
        for i, (g, p) in enumerate((g, p) for g in GEOMETRIES for p in PARALLAX)
    ],
)
def test_jitted_jax_matches_numpy(name, geometry, parallax):
    prog = scene(name, geometry, parallax, size=SMALL)
    ref = prog.render(*SMALL, {"time": 0.7}, backend="numpy")
    out = prog.render(*SMALL, {"time": 0.7}, backend="jax")
    # XLA reassociates float32 arithmetic; aliased patterns may flip a rare pixel
    close = np.abs(out - ref) <= 2e-3
    assert close.mean() >= 0.995, f"{(~close).sum()} values differ"
