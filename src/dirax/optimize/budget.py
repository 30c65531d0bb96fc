"""The memory a fit needs, checked before the target is resized or the step compiled.

Part of the image-fitting application (`dirax.optimize`): `session.fit_with` calls
`check_fit_memory` before `target_array` resizes the target to the requested size (a
100000x100000 --size used to grow past 3 GB there) and before the batched step is compiled (a
--restarts 100000 used to end in XLA's RESOURCE_EXHAUSTED after the compile). The parts of one
restart come from the compile path's estimate (`dirax.compile.memory_estimate`, see
`dirax.backends.memory`); a fit runs `restarts` of them side by side (`jax.vmap`):

    per restart   the rendered image (fields and tile working set of the forward graph), the
                  gradient graph's tile working set, the cotangent image it reads, and the
                  multi-scale loss's pyramids of the image and the residual (2 images)
    once          the target: decoded, resized, converted and its pyramid (4 images)
"""

from __future__ import annotations

from dirax.backends.memory import MemoryEstimate, format_bytes
from dirax.compile import CompileOptions, check_memory, memory_estimate

# gradient methods whose step differentiates the program's graph by a transform (the others,
# finite differences and SPSA, render through the AD graph: `fit.Objective`)
TRANSFORM_METHODS = ("adelta", "ad")
CHANNELS = 3  # targets are RGB
FLOAT = 4  # bytes of a float32


def fit_estimate(program, size: tuple[int, int], restarts: int, method: str):
    """A `backends.memory.MemoryEstimate` of a fit of `program` at `size` = (width, height)
    with `restarts` restarts by `method`."""
    width, height = size
    samples = width * height
    image = samples * CHANNELS * FLOAT
    transform = method if method in TRANSFORM_METHODS else "ad"
    forward = memory_estimate(program, CompileOptions(shape=(width, height)))
    backward = memory_estimate(program, CompileOptions(transform=transform, shape=(width, height)))
    per_restart = (
        forward.total
        + backward.total
        + image  # the cotangent the gradient reads
        + 2 * image  # the loss's pyramids of the rendered image and of the residual
    )
    each = f"{restarts} restarts x {format_bytes(per_restart)} each"
    return MemoryEstimate(((each, per_restart * restarts), ("the target", 4 * image)))


def check_fit_memory(program, size, options) -> None:
    """Refuse (MemoryLimitError) a fit at `size` whose estimate exceeds `options.max_memory`
    (bytes or '30G'; None: the memory available now); `options` (a `session.FitOptions`) gives
    the restarts and the method. `size` None (the target's own): nothing to check yet."""
    if size is None:
        return
    width, height = size
    restarts = options.restarts
    check_memory(
        fit_estimate(program, (width, height), int(restarts), options.method),
        options.max_memory,
        f"fitting {program.name!r} at {width}x{height} with {restarts} restarts ({options.method})",
        "Use fewer --restarts or a smaller --size.",
    )
