"""`dx.export_glsl` of a smoothed program (`dx.smooth`): the antialiased shader compiles and
draws on a real GL what the JAX render of the smoothed program draws, for the closed-form
rules and for Monte Carlo (the same per-pixel random numbers)."""

from __future__ import annotations

import numpy as np
import pytest

import dirax as dx
from dirax.export import export_glsl, glsl_uniforms
from dirax.optimize.images import psnr
from dirax.shaders import BUILTINS, default_size
from tests.backends.test_glsl import as_displayed, fragment_source, glslang_errors, render_gl

MIN_PSNR = 40.0  # as for every built-in's plain export


@pytest.mark.parametrize(
    ("name", "rule"),
    [("circle", "gaussian"), ("ring", "dorn"), ("circle", "mc:4"), ("olympic_rings", "gaussian")],
)
def test_smoothed_export_draws_like_jax(gl, tmp_path, name, rule):
    aa = dx.smooth(BUILTINS[name], rule=rule)
    size = default_size(BUILTINS[name])
    code = export_glsl(aa, flavour="es300")
    assert glslang_errors(fragment_source(code, "es300"), tmp_path) is None
    got = render_gl(gl, code, size, glsl_uniforms(aa))
    want = as_displayed(aa.render(*size, backend="jax"))
    assert psnr(got, want) >= MIN_PSNR
    # and it is antialiased: the smoothed picture differs from the plain export's at edges
    plain = render_gl(
        gl, export_glsl(BUILTINS[name], flavour="es300"), size, glsl_uniforms(BUILTINS[name])
    )
    assert 0 < np.mean(np.abs(got - plain) > 0.05) < 0.2


def test_smoothed_shadertoy_flavour_writes_the_params_in(tmp_path):
    aa = dx.smooth(BUILTINS["circle"], sigma=1.5)
    code = export_glsl(aa, {"r": 50.0})
    assert "const float p_r = 50.0;" in code
    assert glslang_errors(fragment_source(code, "shadertoy"), tmp_path) is None
