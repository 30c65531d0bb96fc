"""A program's declared layout: `dx.program(size=, raymarch_params=)`, `dx.param(init=,
scale=)`, read back through the program's properties, and carried by `Program.derive`."""

from __future__ import annotations

import numpy as np
import pytest

import dirax as dx
from dirax.dsl.program import DEFAULT_SIZE
from dirax.shaders import circle

SIZE = (40, 30)


@dx.program(
    params={
        "cx": dx.param(20.0, lo=0.0, hi=40.0, init=(10.0, 30.0), scale=8.0),
        "center": dx.param((20.0, 15.0), lo=0.0, hi=40.0, init=((5.0, 5.0), (35.0, 25.0))),
        "r": dx.param(6.0, lo=1.0, hi=20.0),
    },
    size=SIZE,
)
def disks(x, y, p):
    """A disk at (cx, 15) and one at `center`, both of radius r."""
    a = dx.length(dx.vec2(x - p.cx, y - 15.0)) < p.r
    b = dx.length(dx.vec2(x, y) - p.center) < p.r
    return dx.select(a | b, 1.0, 0.0)


def test_declarations_are_read_through_the_program():
    assert disks.default_size == SIZE
    assert disks.init_ranges == {"cx": (10.0, 30.0), "center": ((5.0, 5.0), (35.0, 25.0))}
    assert disks.param_scales == {"cx": 8.0}
    assert disks.raymarch_params == ()


def test_undeclared_layout_takes_the_defaults():
    plain = dx.program(params={"r": dx.param(1.0)})(lambda x, y, p: x * p.r)
    assert plain.default_size == DEFAULT_SIZE == (256, 256)
    assert plain.init_ranges == {} and plain.param_scales == {} and plain.smooth_rules == {}


def test_hinted_adds_fit_hints_to_a_declaration():
    base = dx.param((1.0, 2.0), lo=0.0, hi=3.0)
    hinted = base.hinted(init=(0.5, (1.0, 2.5)), scale=2)
    assert hinted.init == (0.5, (1.0, 2.5)) and hinted.scale == 2.0
    assert (hinted.default, hinted.lo, hinted.hi) == (base.default, base.lo, base.hi)
    assert hinted.named("v") == base.named("v")  # the IR never sees the hints


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"init": 1.0}, "pair"),
        ({"init": (0.0, 1.0, 2.0)}, "pair"),
        ({"init": ((0.0, 1.0, 2.0), 1.0)}, "components"),
        ({"init": (2.0, 1.0)}, "exceeds"),
        ({"scale": 0.0}, "scale"),
        ({"scale": float("inf")}, "scale"),
        ({"scale": True}, "scale"),
    ],
)
def test_bad_fit_hints_are_param_errors(kwargs, match):
    with pytest.raises(dx.ParamError, match=match):
        dx.param((1.0, 2.0), lo=0.0, hi=3.0, **kwargs)


@pytest.mark.parametrize("size", [(0, 10), (10,), (1.5, 2), "64x64", (True, 4)])
def test_bad_sizes_are_param_errors(size):
    with pytest.raises(dx.ParamError, match="size"):
        dx.program(size=size)(lambda x, y, p: x)


def test_raymarch_params_must_be_declared():
    with pytest.raises(dx.ParamError, match="declares no parameter"):
        dx.program(params={"r": dx.param(1.0)}, raymarch_params=("s",))(lambda x, y, p: x)


def test_derive_shares_the_trace_and_carries_the_declarations():
    view = disks.derive(size=(20, 15))
    noisy = dx.with_random_variables(view)
    assert view.trace_owner is disks and noisy.trace_owner is disks
    assert view.default_size == noisy.default_size == (20, 15)
    assert noisy.name == "disks+rv" and noisy.graph.name == "disks+rv"
    assert noisy.noisy == {"cx": (0,), "center": (0, 1), "r": (0,)}
    for program in (view, noisy):
        assert program.init_ranges == disks.init_ranges
        assert program.param_scales == disks.param_scales
        assert program.fn is disks.fn and program.declarations == disks.declarations
    assert [p.name for p in noisy.params][3:] == ["cx__scale", "center__scale", "r__scale"]


def test_derive_steps_compose_like_the_calls_they_stand_for():
    wide = dx.program(params=disks.declarations, size=(60, 45))(disks.fn)
    render = wide.derive(size=(20, 15)).render(20, 15, backend="numpy")
    fine = wide.render(60, 45, backend="numpy")
    np.testing.assert_array_equal(render, fine[1::3, 1::3])  # the centres of 3x3 blocks
    view = disks.derive(size=(20, 15))
    assert view.derive(size=(20, 15)) is view and disks.derive() is disks
    assert dx.with_random_variables(circle).noisy == {"cx": (0,), "cy": (0,), "r": (0,)}
    assert circle.noisy == {} and circle.passes == ()


def test_without_after_derive_retraces_and_keeps_the_passes():
    from tests.dsl.test_components import two_disks

    noisy = dx.with_random_variables(two_disks.derive(size=(20, 16)))
    reduced = noisy.without("disk_b")
    assert reduced.removed == {"disk_b"} and reduced.passes == noisy.passes
    assert reduced.trace_owner is not noisy.trace_owner
    assert reduced.default_size == (20, 16) and reduced.name == noisy.name
    assert [p.name for p in reduced.params] == [p.name for p in noisy.params]
    clean = {k: 0.0 * np.asarray(v) for k, v in noisy.defaults.items() if k.endswith("__scale")}
    np.testing.assert_array_equal(
        reduced.render(20, 16, clean, backend="numpy"),
        two_disks.without("disk_b").derive(size=(20, 16)).render(20, 16, backend="numpy"),
    )
