"""A dirax program as a plain JAX function whose VJP is a chosen gradient method.

`jax_function(program, width, height, method="ad")` returns `f(params) -> image` wrapped in
`jax.custom_vjp`: the forward pass runs the lowered program, the backward pass runs the lowered
gradient graph, both from the compile path (`dirax.compile`, which keeps them: a second
`jax_function` of the same program and grid lowers nothing again). So `jax.jit`, `jax.grad`,
`jax.vmap` and optax compose with it, and any JAX loss can sit on top.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from dirax.compile import CompileOptions, lower
from dirax.errors import GradientError, ParamError, check_seed
from dirax.gradients import adelta_options

# gradient method -> transform name in compile.TRANSFORMS
JAX_METHODS = {"ad": "ad", "adelta": "adelta"}


def jax_function(
    program, width=None, height=None, method="ad", *, shape=None, seed=0, assignment="average"
):
    """`f(params_dict, seed=None) -> jnp image` ((H, W) or (H, W, C)); gradients by `method`.

    `assignment` (method="adelta"): "average", the dissertation's split of each edge's jump
    between the two samples beside it, or "root", to the pixels the edge crosses
    (transforms.adelta.assignment); the gradient of an image-wide loss hardly differs.

    `seed` (an int or a traced uint32) feeds the program's `dx.random()` streams; it defaults to
    the `seed` given here, so programs with random variables can redraw noise per iteration.
    """
    if method not in JAX_METHODS:
        raise GradientError(
            f"jax_function supports methods {', '.join(JAX_METHODS)}; got {method!r}"
        )
    dims = program.grid_dims(width, height, shape)
    default_seed = check_seed(seed)
    forward = lower(program, CompileOptions(shape=dims))
    adelta = adelta_options(assignment)
    backward = lower(
        program, CompileOptions(transform=JAX_METHODS[method], adelta=adelta, shape=dims)
    )
    full_params = params_merger(program)
    channels = program.output_size

    def image(fields):
        return fields[0] if channels == 0 else jnp.stack(fields, axis=-1)

    @jax.custom_vjp
    def f_seeded(params, noise_seed):
        fields, _ = forward(full_params(params), {}, noise_seed)
        return image(fields)

    def f_fwd(params, noise_seed):
        return f_seeded(params, noise_seed), (params, noise_seed)

    def f_bwd(residuals, cot):
        params, noise_seed = residuals
        cot_fields = [cot] if channels == 0 else [cot[..., c] for c in range(channels)]
        inputs = {f"cot:{i}": c for i, c in enumerate(cot_fields)}
        _, sums = backward(full_params(params), inputs, noise_seed)
        return (grads_of(program, params, sums), None)  # the seed is not differentiable

    f_seeded.defvjp(f_fwd, f_bwd)

    def f(params, seed=None):
        chosen = default_seed if seed is None else seed
        return f_seeded(params, jnp.asarray(chosen, dtype=jnp.uint32))

    f.program = program
    f.shape = dims
    return f


def params_merger(program):
    """`params -> every parameter as a flat float32 vector`: the user's values (checked against
    the declarations) over the defaults."""
    defaults = {p.name: np.asarray(p.default, dtype=np.float32) for p in program.params}
    specs = {p.name: p for p in program.params}

    def full_params(params):
        unknown = [k for k in params if k not in specs]
        if unknown:
            raise ParamError(
                f"program {program.name!r} has no parameter {unknown}; it has {list(specs)}"
            )
        merged = dict(defaults)
        for k, v in params.items():
            v = jnp.asarray(v, dtype=jnp.float32)
            if v.size != specs[k].size:
                raise ParamError(
                    f"parameter {k!r} takes {specs[k].size} value(s), got shape {v.shape}"
                )
            merged[k] = v.reshape(-1)
        return merged

    return full_params


def grads_of(program, params, sums):
    """The summed adjoint densities (one per parameter component, in declaration order) as a
    dict shaped like `params`: only the parameters the caller passed get a gradient."""
    grads, k = {}, 0
    for spec in program.params:
        part = jnp.stack(sums[k : k + spec.size])
        k += spec.size
        if spec.name in params:
            grads[spec.name] = part.reshape(jnp.shape(params[spec.name])).astype(
                jnp.result_type(params[spec.name], jnp.float32)
            )
    return grads
