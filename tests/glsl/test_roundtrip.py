"""Every built-in through GLSL and back: `dx.export_glsl` then `dx.from_glsl` gives the same
parameters, the same picture and the same Aδ gradients (NumPy reference backend, small sizes;
benchmarks/glsl_roundtrip.py checks every parameter of every built-in in both flavours)."""

from __future__ import annotations

import numpy as np
import pytest

import dirax as dx
from dirax.optimize.space import resampled
from dirax.shaders import BUILTINS
from tests.glsl.helpers import as_rgb, relative, small_size

ACROSS = 10
# dx.raymarch records its loop so that Aδ differentiates the loop as a whole (Eqs. 3.6, 3.10);
# its export is the unrolled loop, which imports as plain code: same picture, other gradients
# (measured for tf_raymarch and gear; siggraph_logo's 6.7k nodes are too slow for a test)
RAYMARCH_LOOPS = {"tf_raymarch", "gear", "siggraph_logo"}


@pytest.fixture(scope="module")
def imported():
    return {name: dx.from_glsl(dx.export_glsl(p), name=name) for name, p in BUILTINS.items()}


def assert_same_params(back, program):
    """Names and shapes exactly; defaults and ranges to the 6 digits the export writes."""
    assert [(p.name, p.is_vector) for p in back.params] == [
        (p.name, p.is_vector) for p in program.params
    ]
    for got, want in zip(back.params, program.params, strict=True):
        for field in ("default", "lo", "hi"):
            assert getattr(got, field) == pytest.approx(getattr(want, field), rel=1e-5), field


@pytest.mark.filterwarnings("ignore::dirax.NonFiniteWarning")
@pytest.mark.parametrize("name", sorted(BUILTINS))
def test_builtin_round_trip_renders_the_same(imported, name):
    program, back = BUILTINS[name], imported[name]
    assert_same_params(back, program)
    size = small_size(program, ACROSS)
    a = as_rgb(resampled(program, size).render(*size, backend="numpy"), program.output_size == 0)
    b = np.asarray(resampled(back, size).render(*size, backend="numpy"), np.float64)
    # the export writes constants as float32 literals: float32 tolerance
    np.testing.assert_allclose(b, a, rtol=1e-4, atol=2e-4)


@pytest.mark.filterwarnings("ignore::dirax.NonFiniteWarning")
@pytest.mark.parametrize("name", sorted(set(BUILTINS) - RAYMARCH_LOOPS))
def test_builtin_round_trip_has_the_same_adelta_gradient(imported, name):
    program, back = BUILTINS[name], imported[name]
    spec = program.params[-1]
    size = small_size(program, ACROSS)
    a, b = resampled(program, size), resampled(back, size)
    expected = as_rgb(
        a.gradient_map(None, spec.name, *size, backend="numpy"),
        program.output_size == 0,
        spec.is_vector,
    )
    got = np.asarray(b.gradient_map(None, spec.name, *size, backend="numpy"), np.float64)
    assert relative(expected, got) < 1e-3, spec.name


def test_es300_flavour_round_trips_with_uniforms():
    program = BUILTINS["ring"]
    back = dx.from_glsl(dx.export_glsl(program, flavour="es300"), name="ring")
    assert_same_params(back, program)
    values = {"cx": 100.0, "r": 50.0}
    a = np.asarray(program.render(24, 24, values, backend="numpy"))
    np.testing.assert_allclose(back.render(24, 24, values, backend="numpy"), a, atol=1e-5)
