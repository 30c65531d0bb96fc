"""The derivation passes (`transforms/resample.py`, `transforms/random_variables.py`): the
graph a derived program gets is, node for node, the one re-tracing a wrapped function gave
(the way `resampled` and `with_random_variables` built programs before they were passes)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import dirax as dx
from dirax.analysis import dirac_params
from dirax.dsl.functions import random
from dirax.dsl.params import Param
from dirax.dsl.values import Vec
from dirax.ir.graph import topo_order
from dirax.ir.ops import Op
from dirax.ir.regions import march_loops
from dirax.random_variables import FIRST_STREAM, SCALE_SUFFIX, param_scale
from dirax.shaders import circle, olympic_rings, rope, tf_raymarch
from dirax.transforms.resample import resampled
from tests.dsl.test_components import two_disks


def _declarations(program) -> dict:
    """Every parameter, declared as the program declares it (the copies carried the hints)."""
    plain = {s.name: Param(s.default, s.lo, s.hi, s.is_vector) for s in program.params}
    return {**plain, **program.declarations}


def retraced_resample(program, size):
    """The old `optimize.space.resampled`: trace fn(x * sx, y * sy, p)."""
    (w0, h0), (w, h) = program.default_size, size
    sx, sy = w0 / w, h0 / h
    fn = program.fn

    def view(x, y, p):
        return fn(x * sx, y * sy, p)

    return dx.Program(view, _declarations(program), program.axes, program.name, program.removed)


def retraced_random_variables(program, scale=1.0):
    """The old `with_random_variables`: a wrapper that perturbs p before calling fn."""
    from dirax.raymarching import loop_params

    dirac, loops = dirac_params(program.graph), loop_params(program.graph)
    specs = {s.name: s for s in program.params}
    noisy = {
        s.name: [i for i in range(s.size) if (s.name, i) in dirac]
        for s in program.params
        if s.name not in loops and any((s.name, i) in dirac for i in range(s.size))
    }
    declarations = _declarations(program)
    for name in noisy:
        init = (scale,) * specs[name].size if specs[name].is_vector else scale
        declarations[name + SCALE_SUFFIX] = dx.param(init, lo=0.0, hi=10.0)

    def perturbed(*args):
        *axes, p = args
        values, stream = {}, FIRST_STREAM
        for name, spec in specs.items():
            value = getattr(p, name)
            if name in noisy:
                s = getattr(p, name + SCALE_SUFFIX)
                comps = list(value) if spec.is_vector else [value]
                scales = list(s) if spec.is_vector else [s]
                for i in noisy[name]:
                    jitter = random(stream) - 0.5
                    stream += 1
                    span = param_scale(program, name, spec.lo[i], spec.hi[i])
                    comps[i] = comps[i] + scales[i] * span * jitter
                value = (
                    (Vec(*comps) if spec.size <= 4 else tuple(comps))
                    if spec.is_vector
                    else comps[0]
                )
            values[name] = value
        return program.fn(*axes, SimpleNamespace(**values))

    name = f"{program.name}+rv"
    return dx.Program(perturbed, declarations, program.axes, name, program.removed)


def canonical(graph):
    """Everything about a graph but its node ids: nodes in traversal order (op, arg, sources
    by position), the order they were created in, outputs, parameters, loop records."""
    records = [n for loop in march_loops(graph) for n in loop.nodes()]
    nodes = topo_order((*graph.outputs, *records))
    at = {n.id: k for k, n in enumerate(nodes)}
    return (
        graph.name,
        [(n.op, n.dtype, n.arg, tuple(at[s.id] for s in n.src)) for n in nodes],
        [at[n.id] for n in sorted(nodes, key=lambda n: n.id)],
        [at[o.id] for o in graph.outputs],
        [at[n.id] for n in records],
        graph.params,
        graph.output_names,
        graph.axes,
    )


def creation_order(graph):
    """The graph's own nodes (records left out) by creation, as traversal positions."""
    at = {n.id: k for k, n in enumerate(graph.nodes)}
    return [at[n.id] for n in sorted(graph.nodes, key=lambda n: n.id)]


@pytest.mark.parametrize(
    "program, size",
    [(circle, (64, 64)), (circle, (256, 100)), (olympic_rings, (96, 40)), (rope, (60, 60))],
)
def test_resample_pass_is_the_retraced_wrapper(program, size):
    derived = program.derive(size=size)
    assert canonical(derived.graph) == canonical(retraced_resample(program, size).graph)
    assert derived.default_size == size and derived.fn is program.fn
    assert derived.trace_owner is program  # the trace is shared, not redone


def test_resample_pass_moves_the_loop_records_and_chains_their_axis_derivatives():
    """The record's d f / d axis get the factor s as the old trace's AD did. Those few record
    nodes are created after the rest here, so the creation order of the record nodes differs,
    not that of the program's own nodes, nor any node, operand order or value."""
    size = (24, 20)
    derived, old = tf_raymarch.derive(size=size), retraced_resample(tf_raymarch, size)
    assert march_loops(derived.graph)
    new_form, old_form = canonical(derived.graph), canonical(old.graph)
    assert new_form[:2] == old_form[:2] and new_form[3:] == old_form[3:]
    assert creation_order(derived.graph) == creation_order(old.graph)  # the program's own nodes
    cotangent = np.random.default_rng(0).normal(size=(size[1], size[0], 3))
    grads = [p.vjp({}, cotangent, method="adelta", backend="numpy") for p in (derived, old)]
    for name, value in grads[1].items():
        np.testing.assert_array_equal(grads[0][name], value)


def test_resample_pass_multiplies_each_axis_by_its_scale():
    graph = resampled(circle.graph, (2.0, 1.0))  # x * 2; y * 1 folds to y
    (x_scaled,) = [n for n in graph.nodes if n.op is Op.MUL and Op.AXIS in {s.op for s in n.src}]
    assert {(s.op, s.arg) for s in x_scaled.src} == {(Op.AXIS, 0), (Op.CONST, 2.0)}
    assert circle.derive(size=circle.default_size) is circle


@pytest.mark.parametrize("program", [circle, olympic_rings, two_disks, rope])
def test_random_variable_pass_is_the_retraced_wrapper(program):
    derived = dx.with_random_variables(program)
    assert canonical(derived.graph) == canonical(retraced_random_variables(program).graph)
    assert [p.name for p in derived.params] == [
        p.name for p in retraced_random_variables(program).params
    ]


def test_random_variables_over_a_resampled_program_and_after_removal():
    view = olympic_rings.derive(size=(96, 64))
    noisy = dx.with_random_variables(view)
    old = retraced_random_variables(retraced_resample(olympic_rings, (96, 64)))
    assert canonical(noisy.graph)[1:] == canonical(old.graph)[1:]
    reduced = dx.with_random_variables(two_disks).without("disk_b")
    old = retraced_random_variables(two_disks)
    old = dx.Program(old.fn, _declarations(old), old.axes, old.name, {"disk_b"})
    assert canonical(reduced.graph) == canonical(old.graph)
