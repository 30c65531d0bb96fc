"""Parameter values that do not fit a program's declaration."""

from __future__ import annotations

import warnings

import pytest

import dirax as dx
from dirax.errors import ParamError
from dirax.shaders import circle, olympic_rings


def render_error(program, params) -> str:
    with pytest.raises(ParamError) as info:
        program.render(8, 8, params, backend="numpy")
    return str(info.value)


def test_unknown_name_with_did_you_mean():
    message = render_error(circle, {"radius": 3.0})
    assert "has no parameter 'radius'" in message
    message = render_error(circle, {"colr": (1, 0, 0)})
    assert "did you mean 'color'?" in message
    assert "cx, cy, r, color" in message  # lists what the program declares


def test_several_unknown_names_at_once():
    message = render_error(olympic_rings, {"ring0_centre": (1, 2), "ring1_radus": 3})
    assert "did you mean 'ring0_center'?" in message
    assert "did you mean 'ring1_radius'?" in message


def test_wrong_vector_size():
    message = render_error(circle, {"color": (1.0, 0.5)})
    assert "'color'" in message and "a vector of 3" in message and "got 2 value(s)" in message


def test_vector_for_a_scalar():
    message = render_error(circle, {"r": [1.0, 2.0]})
    assert "'r'" in message and "takes one number" in message


def test_non_numbers():
    assert "must be numbers" in render_error(circle, {"r": "big"})
    assert "must be numbers" in render_error(circle, {"r": True})
    assert "flat sequence" in render_error(circle, {"color": [[1, 0, 0]]})


def test_not_finite():
    assert "not finite" in render_error(circle, {"r": float("nan")})


def test_out_of_range_is_a_warning_not_an_error():
    with pytest.warns(dx.ParamRangeWarning) as record:
        image = circle.render(8, 8, {"r": 1000.0}, backend="numpy")
    assert image.shape == (8, 8, 3)
    message = str(record[0].message)
    assert "'r'" in message and "outside its declared range [1, 160]" in message


def test_in_range_values_do_not_warn():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        circle.render(8, 8, {"r": 3.0, "color": [0, 1, 0]}, backend="numpy")


def test_bad_declaration():
    with pytest.raises(ParamError, match="exceeds"):
        dx.param(1.0, lo=2.0, hi=0.0)
    with pytest.raises(ParamError, match="3 components"):
        dx.param((1.0, 2.0), lo=(0.0, 0.0, 0.0))
