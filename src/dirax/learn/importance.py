"""The trace analyses of ch. 6 §6.6: feature importance (Eq. 6.5) and trace subsets (§6.6.2).

Sits on `dirax.learn.task` (a trained run's session) and JAX. For a model trained with loss
L, inputs z^l (l = 1..𝒯) over M x N pixels and K examples, the first-order Taylor importance
of feature l is

    Θ(z^l) = (1/K) Σ_k | (1/(M·N)) Σ_{m,n} (∂L_k/∂z^l_{m,n}) · z^l_{m,n} |

(the absolute value after the spatial mean, before the mean over examples; z whitened, as
the model sees it; L_k the L2 loss of example k). Since the network treats the examples of a
batch independently, ∂(Σ_j L_j)/∂z_k = ∂L_k/∂z_k: one gradient of the summed loss gives every
example's. The subsets of §6.6.2 pick N of the 𝒯 channels: Oracle the N with the largest Θ,
Opponent the N with the smallest, Uniform every n-th (the default reduction); every subset
keeps the colour channels (the network's identity start copies them), counted in N.

`analyze(folder, program)` is `dirax learn analyze DIR`: Θ of a finished run's trace model
(best-validation parameters) on its validation tiles, written to importance.json.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from dirax.errors import LearnError
from dirax.optimize import rundir

IMPORTANCE_FILE = "importance.json"
RULES = ("oracle", "uniform", "opponent")
CHUNK = 4  # examples per gradient


def feature_importance(apply, inputs: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Θ per input channel (C,) of `apply` ((B, H, W, C) -> (B, H', W', 3)) on K = B
    examples against `reference` (B, H', W', 3), Eq. 6.5 with L the per-example L2."""
    import jax
    import jax.numpy as jnp

    def total_loss(x, y):
        return jnp.sum(jnp.mean((apply(x) - y) ** 2, axis=(1, 2, 3)))

    grad = jax.jit(jax.grad(total_loss))
    per_example = []
    for i in range(0, len(inputs), CHUNK):
        x = jnp.asarray(inputs[i : i + CHUNK], jnp.float32)
        g = grad(x, jnp.asarray(reference[i : i + CHUNK], jnp.float32))
        per_example.append(np.abs(np.asarray(jnp.mean(g * x, axis=(1, 2)))))
    return np.concatenate(per_example).mean(axis=0)


def subset(theta: np.ndarray, rule: str, budget: int, keep=(0, 1, 2)) -> tuple[int, ...]:
    """`budget` channel indices of a trace with importance `theta` (one per channel), the
    `keep` channels among them: Oracle the largest Θ, Opponent the smallest, Uniform every
    n-th channel with n = round(𝒯 / budget) (then as many as the others get)."""
    count = len(theta)
    if not len(keep) <= budget <= count:
        raise LearnError(f"a subset takes between {len(keep)} and {count} channels, not {budget}")
    rest = [i for i in range(count) if i not in keep]
    wanted = budget - len(keep)
    if rule == "uniform":
        stride = max(1, round(count / budget))
        picked = [i for i in range(0, count, stride) if i not in keep][:wanted]
    elif rule in ("oracle", "opponent"):
        order = sorted(rest, key=lambda i: (theta[i], -i), reverse=rule == "oracle")
        picked = order[:wanted]
    else:
        raise LearnError(f"unknown subset rule {rule!r}: choose one of {', '.join(RULES)}")
    return tuple(sorted({*keep, *picked}))


def run_summary(folder: Path) -> dict:
    """The summary.json of a finished `dirax learn` run in `folder`."""
    path = Path(folder) / "summary.json"
    if not path.is_file():
        raise LearnError(
            f"{str(folder)!r} holds no finished `dirax learn` run (no summary.json): train one "
            "first, e.g. `dirax learn denoise mandelbrot --out DIR`"
        )
    try:
        summary = json.loads(path.read_text())
        summary["run"]["config"]
    except (ValueError, KeyError, TypeError) as error:
        raise LearnError(f"{str(path)!r} is not a dirax learn summary ({error!r})") from error
    return summary


def _task_of(application: str, program, config_values: dict, folder: Path):
    """The application's config (resuming) and task, as the run in `folder` made them."""
    from dirax.learn import denoise, postprocess, simplify

    makers: dict[str, tuple[Any, Any]] = {
        "denoise": (denoise.DenoiseConfig, denoise.make_task),
        "simplify": (simplify.SimplifyConfig, simplify.simplify_task),
        "postprocess": (postprocess.PostprocessConfig, postprocess.postprocess_task),
    }
    if application not in makers:
        raise LearnError(
            f"{str(folder)!r} holds a `learn {application}` run; analyze knows {', '.join(makers)}"
        )
    config_class, make = makers[application]
    config = config_class(**{**config_values, "resume": True})
    return config, make(program, config, folder)


def analyze(folder, program, top: int = 20) -> dict:
    """Θ of the trace model of the run in `folder` on its validation tiles; writes
    importance.json (every channel's Θ, its description, the `top` ranked) and returns it."""
    from dirax.learn import task as shared

    folder = Path(folder)
    run = run_summary(folder)["run"]
    if run.get("features") != "trace":
        raise LearnError(f"the run in {str(folder)!r} learnt from colour only: no trace to rank")
    config, task = _task_of(run.get("application", "denoise"), program, run["config"], folder)
    session = shared.start(task, folder, config)  # loads the checkpoint, or refuses it
    shared.best_models(session)
    val = session.splits["val"]
    raw, jitter = session.source.fixed_inputs(val, 0)
    inputs = shared.model_input(session, "trace", raw, jitter)
    theta = feature_importance(session.runs["trace"].model, inputs, val.reference)
    channels = len(task.layout.descriptions)
    names = [*task.layout.descriptions, "offset x", "offset y"][: len(theta)]
    ranked = sorted(range(len(theta)), key=lambda i: -theta[i])
    result = {
        "program": run["program"],
        "application": run.get("application", "denoise"),
        "examples": len(val.cameras),
        "theta": [float(t) for t in theta],
        "channels": names,
        "top": [{"channel": i, "theta": float(theta[i]), "what": names[i]} for i in ranked[:top]],
        "trace_channels": channels,
    }
    rundir.write_text(folder / IMPORTANCE_FILE, json.dumps(result, indent=2) + "\n")
    return result
