"""Gradient methods behind one interface: `vjp(program, params, cotangent, method=...)`.

"ad" and "adelta" run a gradient graph (transforms.ad, transforms.adelta) on a backend: one
evaluation whatever the number of parameters. "fd" (central differences, `step=` in parameter
units: 2n renders) and "spsa" (`step=`, `samples=`: 2 renders per sample) perturb the forward
render. All return the same dict, so every method can be compared on the same program.

Graphs and lowered functions come from the compile path (`dirax.compile`), which keeps them:
a second vjp or gradient map with new parameter values runs the function already compiled.
"""

from __future__ import annotations

import difflib
from dataclasses import replace

import numpy as np

from dirax.compile import CompileOptions, compile_graph, evaluate
from dirax.dsl.params import resolve
from dirax.errors import GradientError, check_seed
from dirax.transforms.adelta import AdeltaOptions
from dirax.transforms.adelta.assignment import ASSIGNMENTS

# which pixel keeps an edge's jump in a gradient map (RESULTS.md "Sharp gradient maps")
MAP_ASSIGNMENT = "root"


def cotangent_fields(program, cotangent) -> tuple[tuple[int, ...], dict[str, np.ndarray]]:
    """Grid shape (axis order) and the cotangent split into one field per output channel."""
    cot = np.asarray(cotangent, dtype=np.float64)  # the backend casts to its own dtype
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


def _transform_vjp(
    transform: str, program, params, cotangent, backend, seed, dtype=None, assignment="average"
):
    options = CompileOptions(
        transform=transform, adelta=adelta_options(assignment), backend=backend
    )
    compile_graph(program, options=options)  # transform errors before cotangent errors
    shape, inputs = cotangent_fields(program, cotangent)
    values = resolve(program.params, params, program.name)
    options = replace(options, shape=shape)
    result = evaluate(program, options, values, inputs, seed=seed, dtype=dtype)
    return unflatten(program, result.sums)


def ad_vjp(program, params, cotangent, backend="jax", seed=0, dtype=None):
    """Classic reverse-mode AD: zero through every jump. `dtype` applies to backend="numpy"."""
    return _transform_vjp("ad", program, params, cotangent, backend, seed, dtype)


def adelta_vjp(program, params, cotangent, backend="jax", seed=0, dtype=None, assignment="average"):
    """Aδ: the gradient of the program prefiltered along its sampling axes (ch. 2).
    `assignment` "root" gives each sample the jumps of the edges in its pixel (as
    gradient_map does by default); the sum hardly differs from "average"'s."""
    return _transform_vjp("adelta", program, params, cotangent, backend, seed, dtype, assignment)


def adelta_options(assignment: str) -> AdeltaOptions:
    """Aδ's options for `assignment`, or a GradientError that lists the choices."""
    if assignment not in ASSIGNMENTS:
        raise GradientError(
            f"assignment must be one of {', '.join(ASSIGNMENTS)}, got {assignment!r}"
        )
    return AdeltaOptions(assignment=assignment)


def check_step(step, what: str = "finite-difference") -> float:
    number = isinstance(step, int | float) and not isinstance(step, bool)
    if not (number and np.isfinite(step) and step > 0):
        raise GradientError(f"the {what} step must be a positive number, got {step!r}")
    return float(step)


def _render(program, options: CompileOptions, values, seed) -> np.ndarray:
    """The forward image as float64, (..., C) for vector programs."""
    fields = evaluate(program, options, values, seed=seed).fields
    image = np.stack(fields, axis=-1) if program.output_size else fields[0]
    return image.astype(np.float64)


def fd_vjp(program, params, cotangent, backend="jax", seed=0, step=1e-3):
    """Central differences <c, f(p + h e_i) - f(p - h e_i)> / 2h per parameter component."""
    step = check_step(step)
    shape, _ = cotangent_fields(program, cotangent)
    cot = np.asarray(cotangent, dtype=np.float64)
    base = resolve(program.params, params, program.name)
    options = CompileOptions(backend=backend, shape=shape)
    out = {}
    for spec in program.params:
        grads = np.zeros(spec.size)
        for i in range(spec.size):
            renders = []
            for sign in (1.0, -1.0):
                moved = {k: v.copy() for k, v in base.items()}
                moved[spec.name][i] += sign * step
                renders.append(_render(program, options, moved, seed))
            grads[i] = np.sum(cot * (renders[0] - renders[1])) / (2 * step)
        out[spec.name] = grads if spec.is_vector else grads.reshape(())
    return out


def spsa_vjp(program, params, cotangent, backend="jax", seed=0, step=1e-3, samples=1):
    """Simultaneous perturbation: mean over `samples` Rademacher directions D of
    (L(p + h D) - L(p - h D)) / 2h * D with L = <cotangent, output>; 2 renders per sample."""
    step = check_step(step, "SPSA")
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise GradientError(f"SPSA needs samples >= 1, got {samples!r}")
    shape, _ = cotangent_fields(program, cotangent)
    cot = np.asarray(cotangent, dtype=np.float64)
    base = resolve(program.params, params, program.name)
    options = CompileOptions(backend=backend, shape=shape)
    rng = np.random.default_rng(seed)
    total = {k: np.zeros_like(v) for k, v in base.items()}
    for _ in range(samples):
        direction = {k: rng.choice([-1.0, 1.0], size=v.shape) for k, v in base.items()}
        losses = []
        for sign in (1.0, -1.0):
            moved = {k: v + sign * step * direction[k] for k, v in base.items()}
            image = _render(program, options, moved, seed)
            losses.append(float(np.sum(cot * image)))
        slope = (losses[0] - losses[1]) / (2 * step)
        for k in total:
            total[k] += slope * direction[k] / samples
    return {
        spec.name: total[spec.name] if spec.is_vector else total[spec.name].reshape(())
        for spec in program.params
    }


METHODS = {"ad": ad_vjp, "adelta": adelta_vjp, "fd": fd_vjp, "spsa": spsa_vjp}
TRANSFORM_METHODS = ("ad", "adelta")


def vjp(program, params, cotangent, method="ad", backend="jax", seed=0, **options):
    seed = check_seed(seed)
    if method not in METHODS:
        raise GradientError(
            f"unknown gradient method {method!r}; choose one of: {', '.join(METHODS)}"
        )
    return METHODS[method](program, params, cotangent, backend=backend, seed=seed, **options)


def gradient_map(
    program,
    params,
    name,
    shape,
    method="adelta",
    backend="jax",
    seed=0,
    step=1e-3,
    assignment=MAP_ASSIGNMENT,
):
    """Per-pixel d output / d `name`: (*grid, C) arrays, plus a trailing axis for vectors.

    For ad/adelta it is the per-sample adjoint density of a one-hot cotangent per channel, so
    summing the map over pixels gives the vjp with an all-ones cotangent. `assignment` (Aδ
    only) says which pixel keeps an edge's jump: "root" the pixels the edge crosses,
    "average" half to each sample beside it (transforms.adelta.assignment).
    """
    adelta = adelta_options(assignment)
    spec = next((p for p in program.params if p.name == name), None)
    if spec is None:
        known = [p.name for p in program.params]
        close = difflib.get_close_matches(str(name), known, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise GradientError(
            f"program {program.name!r} has no parameter {name!r}{hint}; it has: {', '.join(known)}"
        )
    values = resolve(program.params, params, program.name)
    seed = check_seed(seed)
    channels = max(program.output_size, 1)
    grid_array = tuple(reversed(shape))
    if method == "fd":
        return _fd_map(program, values, spec, shape, backend, seed, check_step(step))
    if method not in TRANSFORM_METHODS:
        raise GradientError(f"gradient_map supports {', '.join(TRANSFORM_METHODS)} and fd")
    graph = compile_graph(program, options=CompileOptions(transform=method, adelta=adelta))
    wanted = graph.record.gradient.outputs_of(name)
    # the chosen densities per sample: one graph and one lowering per (program, name, grid)
    options = CompileOptions(
        transform=method, adelta=adelta, fields=tuple(wanted), backend=backend, shape=shape
    )
    out = np.zeros((*grid_array, channels, spec.size))
    for c in range(channels):
        inputs = {k: np.zeros(grid_array, np.float32) for k in graph.inputs}
        inputs[f"cot:{c}"] = np.ones(grid_array, np.float32)
        fields = evaluate(program, options, values, inputs, seed=seed).fields
        out[..., c, :] = np.stack(fields, axis=-1)
    return _squeeze_map(program, spec, out)


def _fd_map(program, values, spec, shape, backend, seed, step):
    options = CompileOptions(backend=backend, shape=shape)
    maps = []
    for i in range(spec.size):
        renders = []
        for sign in (1.0, -1.0):
            moved = {k: v.copy() for k, v in values.items()}
            moved[spec.name][i] += sign * step
            image = _render(program, options, moved, seed)
            renders.append(image if program.output_size else image[..., None])
        maps.append((renders[0] - renders[1]) / (2 * step))
    return _squeeze_map(program, spec, np.stack(maps, axis=-1))


def _squeeze_map(program, spec, out):
    if program.output_size == 0:
        out = out[..., 0, :]
    return out if spec.is_vector else out[..., 0]
