"""Gradient methods behind one interface: `vjp(program, params, cotangent, method=...)`.

"ad" runs the classic reverse-mode gradient graph (transforms.ad) on a backend; "fd" is
central finite differences of the forward render (`step=`, in parameter units), O(n) renders
for n parameter components. Later methods (Aδ, SPSA) register here too, so every method can be
compared on the same program.
"""

from __future__ import annotations

import numpy as np

from dirax.backends import get_backend
from dirax.compile import compile_graph
from dirax.dsl.params import resolve
from dirax.errors import GradientError


def cotangent_fields(program, cotangent) -> tuple[tuple[int, ...], dict[str, np.ndarray]]:
    """Grid shape (axis order) and the cotangent split into one field per output channel."""
    cot = np.asarray(cotangent, dtype=np.float32)
    shape = program.grid_shape_of(cot)
    channels = [cot] if program.output_size == 0 else [cot[..., c] for c in range(cot.shape[-1])]
    return shape, {f"cot:{i}": c for i, c in enumerate(channels)}


def unflatten(program, sums) -> dict[str, np.ndarray]:
    """Summed gradient outputs (one per component, declaration order) -> dict of param shapes."""
    out, k = {}, 0
    for spec in program.params:
        values = np.asarray([float(s) for s in sums[k : k + spec.size]])
        out[spec.name] = values if spec.is_vector else values.reshape(())
        k += spec.size
    return out


def ad_vjp(program, params, cotangent, backend="jax", seed=0):
    """Classic reverse-mode AD: zero through every jump."""
    graph = compile_graph(program, "ad")
    shape, inputs = cotangent_fields(program, cotangent)
    values = resolve(program.params, params, program.name)
    result = get_backend(backend).evaluate(graph, shape, values, inputs, seed=seed)
    return unflatten(program, result.sums)


def fd_vjp(program, params, cotangent, backend="jax", seed=0, step=1e-3):
    """Central differences <c, f(p + h e_i) - f(p - h e_i)> / 2h per parameter component."""
    if not (isinstance(step, int | float) and step > 0 and np.isfinite(step)):
        raise GradientError(f"the finite-difference step must be a positive number, got {step!r}")
    shape, _ = cotangent_fields(program, cotangent)
    cot = np.asarray(cotangent, dtype=np.float64)
    base = resolve(program.params, params, program.name)
    graph = compile_graph(program)
    module = get_backend(backend)

    def render(values):
        fields = module.evaluate(graph, shape, values, seed=seed).fields
        return np.stack(fields, axis=-1) if program.output_size else fields[0]

    out = {}
    for spec in program.params:
        grads = np.zeros(spec.size)
        for i in range(spec.size):
            renders = []
            for sign in (1.0, -1.0):
                moved = {k: v.copy() for k, v in base.items()}
                moved[spec.name][i] += sign * step
                renders.append(render(moved).astype(np.float64))
            grads[i] = np.sum(cot * (renders[0] - renders[1])) / (2 * step)
        out[spec.name] = grads if spec.is_vector else grads.reshape(())
    return out


METHODS = {"ad": ad_vjp, "fd": fd_vjp}


def vjp(program, params, cotangent, method="ad", backend="jax", seed=0, **options):
    if method not in METHODS:
        raise GradientError(
            f"unknown gradient method {method!r}; choose one of: {', '.join(METHODS)}"
        )
    return METHODS[method](program, params, cotangent, backend=backend, seed=seed, **options)
