"""Python that cannot be traced: `if` on a traced value, `x ** traced`, wrong return values."""

from __future__ import annotations

import pytest

import dirax as dx
from dirax.errors import TraceError

HERE = __file__


def trace_error(program) -> str:
    with pytest.raises(TraceError) as info:
        program.render(4, 4, backend="numpy")
    return str(info.value)


def test_python_if_on_a_traced_value():
    @dx.program(params={"r": dx.param(2.0)})
    def branchy(x, y, p):
        if x > p.r:  # the offending line
            return 1.0
        return 0.0

    message = trace_error(branchy)
    assert message.startswith(f"{HERE}:")
    assert "if x > p.r:" in message
    assert "dx.select" in message


def test_and_or_on_traced_conditions_point_to_operators():
    @dx.program(params={"r": dx.param(2.0)})
    def anded(x, y, p):
        return dx.select(x > p.r and y > p.r, 1.0, 0.0)

    message = trace_error(anded)
    assert HERE in message and "&, |, ~" in message


def test_traced_exponent():
    @dx.program(params={"k": dx.param(2.0)})
    def powered(x, y, p):
        return 2.0**x

    message = trace_error(powered)
    assert HERE in message and "dx.pow(base, exponent)" in message
    assert "2.0**x" in message


def test_traced_exponent_on_the_right():
    @dx.program(params={"k": dx.param(2.0)})
    def powered(x, y, p):
        return x**p.k

    message = trace_error(powered)
    assert "constant exponent" in message and "dx.pow" in message


def test_math_module_on_a_traced_value():
    import math

    @dx.program(params={"k": dx.param(2.0)})
    def mathy(x, y, p):
        return math.sin(x)

    message = trace_error(mathy)
    assert HERE in message and "Python float" in message


def test_wrong_return_type():
    @dx.program(params={"k": dx.param(2.0)})
    def returns_str(x, y, p):
        return "red"

    assert "returned str" in trace_error(returns_str)


def test_plain_python_exception_names_the_user_line():
    @dx.program(params={"k": dx.param(2.0)})
    def crashing(x, y, p):
        return p.missing

    message = trace_error(crashing)
    assert "failed while being traced" in message and HERE in message
    assert "AttributeError" in message
