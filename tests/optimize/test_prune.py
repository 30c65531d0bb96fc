"""Pruning unused components after a fit: the off-image and the hidden ones go, the visible
ones stay, the tolerance is relative, and a program without components comes back as it is."""

from __future__ import annotations

import numpy as np
import pytest

import dirax as dx
from dirax.errors import DiraxError, NonFiniteError
from dirax.optimize.prune import PruneResult, prune
from dirax.shaders.olympic_rings import olympic_rings

W, H = 48, 40
# name, centre, radius, colour: painted in this order over black
DISKS = [
    ("hidden", (20.0, 18.0), 6.0, (0.2, 0.4, 0.9)),  # covered entirely by "visible"
    ("visible", (21.0, 19.0), 11.0, (0.9, 0.3, 0.1)),
    ("offimage", (90.0, 20.0), 8.0, (0.1, 0.9, 0.2)),  # right of the 48-pixel-wide image
    ("small", (40.0, 33.0), 2.0, (0.9, 0.9, 0.9)),  # a few pixels
]


def _program(disks):
    params = {}
    for name, center, radius, color in disks:
        params[f"{name}_c"] = dx.param(center, lo=-100.0, hi=200.0)
        params[f"{name}_r"] = dx.param(radius, lo=0.0, hi=50.0)
        params[f"{name}_col"] = dx.param(color, lo=0.0, hi=1.0)

    def disks_fn(x, y, p):
        """Disks painted in order over black, each a removable component."""
        color = dx.vec3(0.0)
        for name, *_ in disks:
            inside = dx.length(dx.vec2(x, y) - getattr(p, f"{name}_c")) < getattr(p, f"{name}_r")
            painted = dx.select(inside, getattr(p, f"{name}_col"), color)
            color = dx.eliminate_if_unused(name, painted, color)
        return color

    return dx.program(params=params, axes=("x", "y"), name="disks")(disks_fn)


def _mse_loss(target, calls=None):
    def loss(program, params):
        if calls is not None:
            calls.append(program.removed)
        image = program.render(W, H, params, backend="numpy")
        return float(np.mean((image - target) ** 2))

    return loss


def test_prune_drops_the_off_image_and_the_hidden_components():
    program = _program(DISKS[:3])
    target = program.render(W, H, backend="numpy")
    calls = []
    result = prune(program, {}, _mse_loss(target, calls))
    assert isinstance(result, PruneResult)
    assert result.removed == ("hidden", "offimage")
    assert result.program.removed == {"hidden", "offimage"}
    assert result.loss_before == result.loss_after == 0.0
    # greedy in trace order, each try on top of the components already removed
    assert calls == [frozenset(), {"hidden"}, {"hidden", "visible"}, {"hidden", "offimage"}]
    assert len(result.program.graph.nodes) < len(program.graph.nodes)
    np.testing.assert_array_equal(result.program.render(W, H, backend="numpy"), target)


def test_tolerance_is_relative_to_the_current_loss():
    program = _program([DISKS[1], DISKS[3]])
    target = program.render(W, H, backend="numpy")
    target[:10, :10] = 0.5  # a mismatch no component explains: the loss starts above zero
    exact = prune(program, {}, _mse_loss(target))
    assert exact.removed == () and exact.program.removed == frozenset()
    loose = prune(program, {}, _mse_loss(target), tolerance=1.0)
    assert loose.removed == ("small",)
    assert exact.loss_before < loose.loss_after <= loose.loss_before * 2.0


def test_program_without_components_comes_back_unchanged():
    plain = dx.program(params={"r": dx.param(5.0)})(lambda x, y, p: dx.select(x < p.r, 1.0, 0.0))
    result = prune(plain, {"r": 7.0}, lambda program, params: 0.25)
    assert result.program is plain
    assert result.removed == ()
    assert result.loss_before == result.loss_after == 0.25


def test_bad_tolerance_and_non_finite_loss_raise():
    program = _program(DISKS[:1])
    with pytest.raises(DiraxError, match="tolerance"):
        prune(program, {}, lambda prog, params: 0.0, tolerance=-0.1)
    with pytest.raises(NonFiniteError, match="without 'hidden'"):
        prune(program, {}, lambda prog, params: float("nan") if prog.removed else 1.0)


@pytest.mark.filterwarnings("ignore::dirax.ParamRangeWarning")  # hidden rings scaled too
def test_prune_olympic_rings_keeps_the_five_visible_rings():
    scaled = {
        k: np.asarray(v) * 0.1
        for k, v in olympic_rings.defaults.items()
        if k.endswith(("_center", "_radius"))
    }
    target = olympic_rings.render(96, 64, scaled, backend="numpy")

    def loss(program, params):
        return float(np.mean((program.render(96, 64, params, backend="numpy") - target) ** 2))

    result = prune(olympic_rings, scaled, loss)
    assert result.removed == tuple(f"ring{i}" for i in range(5, 10))
    assert result.loss_after == 0.0
