"""Removable components (`dx.eliminate_if_unused`, `Program.without`): structures, names,
graphs without the removed nodes, and the rest of the pipeline on programs whose removed
components leave declared parameters unused."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import dirax as dx
from dirax.errors import ParamError, TraceError
from dirax.ir.ops import Op
from dirax.shaders.olympic_rings import olympic_rings

W, H = 40, 32


def _disk_params(prefix, center, radius, color):
    return {
        f"{prefix}_c": dx.param(center, lo=-100.0, hi=200.0),
        f"{prefix}_r": dx.param(radius, lo=0.0, hi=50.0),
        f"{prefix}_col": dx.param(color, lo=0.0, hi=1.0),
    }


@dx.program(
    params={
        **_disk_params("a", (14.0, 15.0), 9.0, (1.0, 0.2, 0.1)),
        **_disk_params("b", (25.0, 17.0), 8.0, (0.1, 0.8, 0.3)),
    },
    axes=("x", "y"),
)
def two_disks(x, y, p):
    """Disk a, then disk b painted over it, on black; each painting step is a component."""
    color = dx.vec3(0.0)
    for name in ("a", "b"):
        inside = dx.length(dx.vec2(x, y) - getattr(p, f"{name}_c")) < getattr(p, f"{name}_r")
        painted = dx.select(inside, getattr(p, f"{name}_col"), color)
        color = dx.eliminate_if_unused(f"disk_{name}", painted, color)
    return color


two_disks.default_size = (W, H)


def _probe(value, fallback, removed=frozenset()):
    """What eliminate_if_unused returns for (value, fallback) built inside a trace."""
    seen = {}

    def fn(x, y, p):
        seen["out"] = dx.eliminate_if_unused("c", value(x, y), fallback(x, y))
        return x

    program = dx.Program(fn, None, ("x", "y"), "probe", removed=removed)
    program.graph  # noqa: B018 - traces
    return seen["out"]


def test_returns_value_or_fallback_with_the_same_structure():
    out = _probe(lambda x, y: (dx.vec3(x, y, 1.0), x * 2), lambda x, y: (dx.vec3(0.0), -1e4))
    assert isinstance(out, tuple) and isinstance(out[0], dx.Vec) and isinstance(out[1], dx.Expr)
    out = _probe(lambda x, y: (dx.vec3(x, y, 1.0), x * 2), lambda x, y: (dx.vec3(0.0), -1e4), {"c"})
    assert isinstance(out[0], dx.Vec) and out[1] == -1e4
    assert all(item == 0.0 for item in out[0])
    assert _probe(lambda x, y: 3.0, lambda x, y: y) == 3.0
    assert isinstance(_probe(lambda x, y: 3.0, lambda x, y: y, {"c"}), dx.Expr)
    nested = _probe(lambda x, y: (x, (y, dx.vec2(x))), lambda x, y: (0.0, (1.0, dx.vec2(y))))
    assert isinstance(nested[1][1], dx.Vec)


@pytest.mark.parametrize(
    ("value", "fallback", "kinds"),
    [
        (lambda x, y: dx.vec3(x), lambda x, y: x, ("vec3", "scalar")),
        (lambda x, y: dx.vec3(x), lambda x, y: dx.vec2(x), ("vec3", "vec2")),
        (lambda x, y: (x, y), lambda x, y: (x,), ("(scalar, scalar)", "(scalar,)")),
        (lambda x, y: x < y, lambda x, y: x, ("traced condition", "scalar")),
        (lambda x, y: "x", lambda x, y: x, ("str", "scalar")),
    ],
)
def test_mismatched_structures_raise(value, fallback, kinds):
    with pytest.raises(TraceError) as info:
        _probe(value, fallback)
    message = str(info.value)
    assert "'c'" in message and all(k in message for k in kinds)
    assert "test_components.py" in message  # the user's line


def test_duplicate_and_bad_names_raise():
    def twice(x, y, p):
        a = dx.eliminate_if_unused("ring", x, 0.0)
        return dx.eliminate_if_unused("ring", a, 0.0)

    with pytest.raises(TraceError, match="'ring' is used twice"):
        dx.Program(twice, None, ("x", "y"), "twice").graph  # noqa: B018
    with pytest.raises(TraceError, match="string name"):
        _probe_named(3)
    with pytest.raises(TraceError, match="inside a dirax program"):
        dx.eliminate_if_unused("outside", 1.0, 0.0)


def _probe_named(name):
    def fn(x, y, p):
        return dx.eliminate_if_unused(name, x, 0.0)

    return dx.Program(fn, None, ("x", "y"), "named").graph


def test_components_in_trace_order_and_removed_nodes_leave_the_graph():
    assert two_disks.components == ("disk_a", "disk_b")
    assert olympic_rings.components == tuple(f"ring{i}" for i in range(10))
    without_b = two_disks.without("disk_b")
    assert without_b.components == ("disk_a", "disk_b")  # removed ones are still named
    assert without_b.removed == {"disk_b"}
    assert len(without_b.graph.nodes) < len(two_disks.graph.nodes)
    params_used = {n.arg[0] for n in without_b.graph.nodes if n.op is Op.PARAM}
    assert params_used == {"a_c", "a_r", "a_col"}
    assert [p.name for p in without_b.params] == [p.name for p in two_disks.params]
    assert dx.Program.without(without_b, "disk_a").graph.count(Op.PARAM) == 0


def test_without_makes_a_new_program_and_unions_the_removed_sets():
    one = two_disks.without(["disk_a"])
    both = one.without(["disk_b"])
    assert two_disks.removed == frozenset() and one.removed == {"disk_a"}
    assert both.removed == {"disk_a", "disk_b"}
    assert both.name == two_disks.name and both.fn is two_disks.fn and both.axes == ("x", "y")
    assert both.default_size == (W, H) and both.__doc__ == two_disks.__doc__
    assert "without=disk_a,disk_b" in repr(both)
    reduced = olympic_rings.without("ring9")
    assert reduced.init_ranges == olympic_rings.init_ranges
    assert reduced.default_size == (960, 640)


def test_without_unknown_component_lists_the_components():
    with pytest.raises(ParamError) as info:
        two_disks.without(["disk_c", "disk_a"])
    message = str(info.value)
    assert "'disk_c'" in message and "disk_a, disk_b" in message
    plain = dx.program(params={"r": dx.param(1.0)})(lambda x, y, p: x * p.r)
    with pytest.raises(ParamError, match="none"):
        plain.without("ring0")
    direct = dx.Program(lambda x, y, p: x, None, ("x", "y"), "direct", removed={"nope"})
    with pytest.raises(ParamError, match="'nope'"):
        direct.graph  # noqa: B018


@pytest.mark.parametrize("backend", ["numpy", "jax"])
def test_rendering_without_a_component_is_rendering_its_fallback(backend):
    """Removing disk a is the same as disk a never being drawn (radius 0)."""
    without_a = two_disks.without("disk_a").render(W, H, backend=backend)
    never_drawn = two_disks.render(W, H, {"a_r": 0.0}, backend=backend)
    np.testing.assert_array_equal(without_a, never_drawn)
    assert not np.array_equal(without_a, two_disks.render(W, H, backend=backend))


@pytest.mark.filterwarnings("ignore::dirax.ParamRangeWarning")
def test_olympic_rings_without_a_ring_is_the_ring_moved_away():
    scaled = {
        k: np.asarray(v) * 0.1
        for k, v in olympic_rings.defaults.items()
        if k.endswith(("_center", "_radius"))
    }
    reduced = olympic_rings.without("ring1").render(96, 64, scaled, backend="numpy")
    far = olympic_rings.render(96, 64, {**scaled, "ring1_center": (-5e3, -5e3)}, backend="numpy")
    np.testing.assert_array_equal(reduced, far)


def test_pipeline_accepts_declared_but_unused_parameters():
    program = two_disks.without("disk_b")
    info = program.info()
    by_name = {p["name"]: p for p in info["params"]}
    assert by_name["b_r"]["dirac"] == [] and by_name["a_r"]["dirac"] == [0]
    cotangent = np.ones((H, W, 3))
    for method in ("ad", "adelta"):
        for backend in ("numpy", "jax"):
            grads = program.vjp({}, cotangent, method=method, backend=backend)
            assert set(grads) == {p.name for p in program.params}
            assert np.all(grads["b_r"] == 0) and np.all(grads["b_c"] == 0), (method, backend)
    assert program.vjp({}, cotangent, method="adelta", backend="numpy")["a_r"] != 0
    fn = dx.jax_function(program, W, H, method="adelta")
    params = {k: jnp.asarray(v, jnp.float32) for k, v in program.defaults.items()}
    grads = jax.grad(lambda q: fn(q).sum())(params)
    assert float(grads["b_r"]) == 0.0 and float(grads["a_r"]) != 0.0
    assert program.gradient_map({}, "b_r", W, H, backend="numpy").max() == 0.0


def test_random_variables_on_top_of_components_keep_them_removable():
    noisy = dx.with_random_variables(two_disks)
    assert noisy.components == ("disk_a", "disk_b")
    reduced = noisy.without("disk_b")
    clean = {k: np.zeros_like(v) for k, v in noisy.defaults.items() if k.endswith("__scale")}
    np.testing.assert_array_equal(
        reduced.render(W, H, clean, backend="numpy"),
        two_disks.without("disk_b").render(W, H, backend="numpy"),
    )
