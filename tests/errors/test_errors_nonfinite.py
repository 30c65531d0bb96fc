"""NaN/Inf produced by a program: a warning by default, a NonFiniteError with check=True that
names the first node to go bad and the user's line that created it."""

from __future__ import annotations

import warnings

import pytest

import dirax as dx
from dirax.errors import NonFiniteError

HERE = __file__


@dx.program(params={"a": dx.param(-1.0)})
def log_of_negative(x, y, p):
    """log of a negative number everywhere."""
    v = dx.log(p.a * x)  # NaN here
    return v + 1.0


@dx.program(params={"a": dx.param(0.0)})
def divide_by_zero_somewhere(x, y, p):
    """1 / 0 on one column only."""
    return 1.0 / (x - 1.5 + p.a)  # Inf at x = 1.5


@pytest.mark.parametrize("backend", ["numpy", "jax"])
def test_warning_by_default(backend):
    with pytest.warns(dx.NonFiniteWarning) as record:
        image = log_of_negative.render(4, 3, backend=backend)
    assert image.shape == (3, 4)
    message = str(record[0].message)
    assert "NaN/Inf at 12 samples" in message and "check=True" in message


@pytest.mark.parametrize("backend", ["numpy", "jax"])
def test_check_names_node_and_user_line(backend):
    with pytest.raises(NonFiniteError) as info:
        log_of_negative.render(4, 3, backend=backend, check=True)
    message = str(info.value)
    assert "first node to do so is log" in message
    assert f"{HERE}:" in message and "v = dx.log(p.a * x)" in message
    assert "dx.max" in message  # says how to guard it


def test_check_counts_only_bad_samples():
    with pytest.raises(NonFiniteError) as info:
        divide_by_zero_somewhere.render(4, 3, backend="numpy", check=True)
    message = str(info.value)
    assert "at 3 samples" in message and "div" in message and "1.0 / (x - 1.5 + p.a)" in message


def test_finite_programs_stay_quiet():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        log_of_negative.render(4, 3, {"a": 1.0}, backend="numpy", check=True)
