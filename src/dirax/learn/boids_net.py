"""The boids network of ch. 6 §6.5.5.1 (spec §3.5) in Flax NNX, its jitted Adam step (optax)
and the model record (validation curve, best parameters) that `boids_learn` trains.

Sits beside `network` (the image network) at the top of `dirax.learn`; it sees only arrays
(S, B, N) -> (S, B, 4). Layers, per flock of B = 40 boids:

    1     1D conv, kernel 1: N -> K, linear, no bias     (feature reduction, per boid)
    2-4   1D conv, kernel 1: K -> 48, 48 -> 48, 48 -> 48 LeakyReLU 0.2
          flatten B x 48
    5-7   fully connected 256, 256, 256                 LeakyReLU 0.2
    8     fully connected B·4                           linear (the new state per boid)

Only layers 1 and 2 depend on (N, K), as in the image network, so the I/O baseline (N = 8)
matches the trace model's weight count at K = `network.matched_width(N, 8)` (1173 for the
spec's N = 1320).

The output is a correction: the network predicts the normalised state after the coarse step
as  naive + f(x), with the last layer starting at zero, so every model starts from the naive
baseline and learns what the coarse step gets wrong (a decision of ours; the text says only
that the output layer has B·4 units). Loss: L2 on that normalised state (§6.5.5.1).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dirax.learn.network import LEAK, WIDTH

HIDDEN = 256
STATE = 4  # x, y, vx, vy per boid


def build_boids_network(boids: int, n_in: int, k: int, seed: int, width: int = WIDTH):
    """The §6.5.5.1 network for `boids` boids of `n_in` features each, first-layer width k."""
    from flax import nnx

    class BoidsNet(nnx.Module):
        """(S, B, N) features and (S, B, 4) naive states -> (S, B, 4) corrected states."""

        def __init__(self, rngs):
            self.reduce = nnx.Linear(n_in, k, use_bias=False, rngs=rngs)
            self.per_boid = nnx.List([nnx.Linear(c, width, rngs=rngs) for c in (k, width, width)])
            sizes = (boids * width, HIDDEN, HIDDEN, HIDDEN)
            self.dense = nnx.List(
                [nnx.Linear(a, b, rngs=rngs) for a, b in zip(sizes, sizes[1:], strict=False)]
            )
            zeros = nnx.initializers.zeros_init()
            self.out = nnx.Linear(
                HIDDEN, boids * STATE, kernel_init=zeros, bias_init=zeros, rngs=rngs
            )

        def __call__(self, x, naive):
            h = self.reduce(x)
            for layer in self.per_boid:
                h = nnx.leaky_relu(layer(h), LEAK)
            h = h.reshape(h.shape[0], -1)
            for layer in self.dense:
                h = nnx.leaky_relu(layer(h), LEAK)
            return naive + self.out(h).reshape(naive.shape)

    return BoidsNet(nnx.Rngs(seed))


def boids_weight_count(boids: int, n_in: int, k: int) -> int:
    """Trainable weights of `build_boids_network(boids, n_in, k)`, without building it."""
    from flax import nnx

    from dirax.learn.network import weight_count

    return weight_count(nnx.eval_shape(lambda: build_boids_network(boids, n_in, k, 0)))


@dataclass
class BoidsRun:
    """One model: its network, Adam state and validation record (lower loss is better)."""

    name: str
    n_in: int
    k: int
    model: object
    optimizer: object
    curve: list[tuple[int, float]] = field(default_factory=list)
    best_loss: float = np.inf
    best_step: int = 0
    best: dict[str, np.ndarray] = field(default_factory=dict)

    def record(self, step: int, loss: float) -> None:
        from dirax.learn.network import state_arrays

        self.curve.append((step, loss))
        if loss < self.best_loss:
            self.best_loss, self.best_step, self.best = loss, step, state_arrays(self.model)


def new_boids_run(name: str, boids: int, n_in: int, k: int, seed: int, learning_rate: float):
    import optax
    from flax import nnx

    model = build_boids_network(boids, n_in, k, seed)
    optimizer = nnx.Optimizer(model, optax.adam(learning_rate), wrt=nnx.Param)
    return BoidsRun(name, n_in, k, model, optimizer)


_JITTED: dict[str, object] = {}


def _jitted(kind: str):
    """One jitted step / forward shared by every model (retraced per input shape only)."""
    if kind not in _JITTED:
        import jax.numpy as jnp
        from flax import nnx

        @nnx.jit
        def step(model, optimizer, x, naive, y):
            def loss_fn(m):
                return jnp.mean((m(x, naive) - y) ** 2)

            loss, grads = nnx.value_and_grad(loss_fn)(model)
            optimizer.update(model, grads)
            return loss

        _JITTED["step"] = step
        _JITTED["forward"] = nnx.jit(lambda m, x, naive: m(x, naive))
    return _JITTED[kind]


def train_boids_step(run: BoidsRun, x: np.ndarray, naive: np.ndarray, y: np.ndarray) -> float:
    """One Adam step on features x (S, B, N), naive states and targets (S, B, 4), normalised."""
    return float(_jitted("step")(run.model, run.optimizer, x, naive, y))


def predict_boids(run: BoidsRun, x: np.ndarray, naive: np.ndarray, chunk: int = 256):
    """The corrected normalised states (S, B, 4), `chunk` flocks per call."""
    forward = _jitted("forward")
    outs = [
        np.asarray(forward(run.model, x[i : i + chunk], naive[i : i + chunk]))
        for i in range(0, len(x), chunk)
    ]
    return np.concatenate(outs)
