"""Why every restart of a fit went NaN/Inf: the first node that did, and the user's line.

Called by `optimize.session` when the loop ends with every restart dropped (the batched step
only sees that a loss or a gradient is not finite). It replays the first restart to drop at
the iteration it dropped, with the reference interpreter's check (`check=True`, the
machinery of `dirax render --check`): first the picture the loss compared, then, when that is
finite, the gradient graph of the fit's method. Either names the first non-finite node and
the line of the program that created it.
"""

from __future__ import annotations

import warnings

import numpy as np

from dirax.backends.common import NonFiniteWarning
from dirax.compile import CompileOptions, evaluate
from dirax.dsl.params import resolve
from dirax.errors import NonFiniteError
from dirax.gradients import cotangent_fields
from dirax.optimize.fit import FitState, noise_seeds

TRANSFORMS = {"adelta": "adelta", "ad": "ad"}  # the gradient graphs of these methods


def first_dropped(state: FitState) -> tuple[int, int]:
    """(restart, iteration) of the first restart to go non-finite: the last iteration each
    ran is the one whose loss or gradient was not finite."""
    running = np.asarray(state.history["running"], dtype=bool).reshape(-1, len(state.status))
    iterations = np.asarray(state.history["iteration"], dtype=np.int64)
    if not len(iterations):
        return 0, state.iteration
    last_row = running.shape[0] - 1 - np.argmax(running[::-1], axis=0)  # per restart
    restart = int(np.argmin(last_row))
    return restart, int(iterations[last_row[restart]])


def explain(objective, model, state: FitState) -> str:
    """What went non-finite first, for the message of a fit whose restarts all dropped."""
    config = objective.config
    restart, iteration = first_dropped(state)
    theta = np.asarray(objective.space.to_theta(np.asarray(state.u[restart], np.float32)))
    params = {name: np.asarray(v) for name, v in objective.space.to_dict(theta).items()}
    seed = int(noise_seeds(config, iteration)[restart])
    where = f"restart {restart}, at iteration {iteration}"
    width, height = config.size
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NonFiniteWarning)
        try:
            image = model.render(width, height, params, backend="numpy", seed=seed, check=True)
        except NonFiniteError as error:
            return f"{where}, in its picture: {error}"
        transform = TRANSFORMS.get(config.method)
        if transform is not None:
            try:
                _check_gradient(model, transform, params, np.ones_like(image), seed)
            except NonFiniteError as error:
                return f"{where}, in its {config.method} gradient: {error}"
    return (
        f"{where}: the picture and the gradient graph are finite there, so the loss or the "
        f"{config.method} update is not (a parameter's range or scale too wide?)"
    )


def _check_gradient(model, transform: str, params: dict, cotangent, seed: int) -> None:
    """The gradient graph of `model` by `transform`, run with the reference check."""
    shape, inputs = cotangent_fields(model, cotangent)
    options = CompileOptions(transform=transform, backend="numpy", shape=shape)
    values = resolve(model.params, params, model.name)
    evaluate(model, options, values, inputs, seed=seed, check=True)


__all__ = ["explain", "first_dropped"]
