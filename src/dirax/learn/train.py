"""Training the trace model and its baselines side by side (spec §5, §12 B1).

Sits on `network` and `data`. Each `ModelRun` is one Fig. 6.3 network with its Adam state
(optax), its validation curve and its best-validation parameters (model selection as the
chapter does: "the model at the epoch with the lowest validation loss"). Every step renders
one batch of 1-SPP features, and every model trains on its channels of that same batch, so
the models differ only in what they see. Loss: L2 on RGB (α = 0 for LPIPS on CPU, §12).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dirax.learn.network import WIDTH, build_network, load_state_arrays, state_arrays

LEARNING_RATE = 1e-3  # "Adam 1e-4 or a bit higher for short runs" (spec §12 B1)


@dataclass
class ModelRun:
    """One model: its network, optimizer and what validation has seen so far."""

    name: str
    n_in: int
    k: int
    model: object
    optimizer: object
    curve: list[tuple[int, float]] = field(default_factory=list)
    best_psnr: float = -np.inf
    best_step: int = 0
    best: dict[str, np.ndarray] = field(default_factory=dict)

    def record(self, step: int, value: float) -> None:
        self.curve.append((step, value))
        if value > self.best_psnr:
            self.best_psnr, self.best_step, self.best = value, step, state_arrays(self.model)


def new_run(
    name: str, n_in: int, k: int, seed: int, learning_rate=LEARNING_RATE, width: int = WIDTH
) -> ModelRun:
    import optax
    from flax import nnx

    model = build_network(n_in, k, seed, width)
    optimizer = nnx.Optimizer(model, optax.adam(learning_rate), wrt=nnx.Param)
    return ModelRun(name, n_in, k, model, optimizer)


def _train_step():
    import jax.numpy as jnp
    from flax import nnx

    @nnx.jit
    def step(model, optimizer, x, y):
        def loss_fn(m):
            return jnp.mean((m(x) - y) ** 2)

        loss, grads = nnx.value_and_grad(loss_fn)(model)
        optimizer.update(model, grads)
        return loss

    return step


_STEP = None


def train_step(run: ModelRun, x: np.ndarray, y: np.ndarray) -> float:
    """One Adam step of `run` on inputs x (B, S+2M, S+2M, n) and targets y (B, S, S, 3)."""
    global _STEP  # one jitted function shared by every run (it retraces per shape only)
    if _STEP is None:
        _STEP = _train_step()
    return float(_STEP(run.model, run.optimizer, x, y))


_FORWARD = None


def predict(model, x: np.ndarray, chunk: int = 4) -> np.ndarray:
    """The model's output for a stack of inputs, `chunk` at a time (one jitted forward)."""
    global _FORWARD  # shared by every model, as _STEP
    if _FORWARD is None:
        from flax import nnx

        _FORWARD = nnx.jit(lambda m, batch: m(batch))
    outs = [np.asarray(_FORWARD(model, x[i : i + chunk])) for i in range(0, len(x), chunk)]
    return np.concatenate(outs)


def optimizer_arrays(run: ModelRun) -> dict[str, np.ndarray]:
    import jax
    from flax import nnx

    leaves = jax.tree_util.tree_leaves(nnx.state(run.optimizer))
    return {f"{i:04d}": np.asarray(v) for i, v in enumerate(leaves)}


def load_optimizer_arrays(run: ModelRun, arrays: dict[str, np.ndarray]) -> None:
    import jax
    from flax import nnx

    state = nnx.state(run.optimizer)
    leaves, treedef = jax.tree_util.tree_flatten(state)
    if len(leaves) != len(arrays):
        raise ValueError(f"optimizer state has {len(leaves)} arrays, checkpoint {len(arrays)}")
    new = [
        jax.numpy.asarray(arrays[f"{i:04d}"], dtype=np.asarray(v).dtype)
        for i, v in enumerate(leaves)
    ]
    nnx.update(run.optimizer, jax.tree_util.tree_unflatten(treedef, new))


def restore(run: ModelRun, params: dict, best: dict, optimizer: dict) -> None:
    load_state_arrays(run.model, params)
    load_optimizer_arrays(run, optimizer)
    run.best = best
