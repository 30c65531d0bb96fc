"""Examples for learning the boids step (ch. 6 §6.5.5.1, spec §8.5 and §12 B3).

Sits on `boids` (the program, its NumPy reference, rollouts) and `features` (dx.trace). An
example is a flock state s_t from a long fine-step rollout, a step size m and the ground
truth s_{t+m} (m fine steps, read off the same rollout). Its inputs come from one coarse step
of size m on s_t, evaluated once as the program's trace: the first 4 channels are the
program's outputs, i.e. the naive baseline; all of them, whitened, are the trace model's
input; the I/O baseline reads (s_t, naive), normalised (8 per boid).

Training examples are augmented by a random permutation of the boid indices (the dynamics
are equivariant: step(P s) = P step(s)), so the trace of the same state is seen in another
order of its all-pairs loop. Step sizes are log-uniform integers in [m_lo, m_hi] (the
authors' geometric sampling). States are normalised "separately for position and velocity
over the training set": one mean per component, one spread for the two positions and one
for the two velocities.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dirax.learn.boids import (
    boids_step,
    evaluate_flocks,
    fine_rollout,
    initial_states,
    permute,
)

SPLIT_SEEDS = {"train": 0, "val": 1, "test": 2}


@dataclass(frozen=True)
class Normalizer:
    """x' = (x − mean) / spread per component; one spread for position, one for velocity."""

    mean: np.ndarray  # (4,)
    spread: np.ndarray  # (4,)

    @staticmethod
    def fit(states: np.ndarray) -> Normalizer:
        flat = np.asarray(states, dtype=np.float64).reshape(-1, 4)
        mean = flat.mean(0)
        spread = np.empty(4)
        for group in ((0, 1), (2, 3)):
            spread[list(group)] = flat[:, group].std() or 1.0
        return Normalizer(mean, spread)

    def apply(self, states: np.ndarray) -> np.ndarray:
        return ((states - self.mean) / self.spread).astype(np.float32)

    def as_dict(self) -> dict:
        return {"mean": self.mean.tolist(), "spread": self.spread.tolist()}


@dataclass
class Examples:
    """A batch: the start states, step sizes and ground truth, and what the coarse step gives."""

    start: np.ndarray  # (S, B, 4) s_t
    m: np.ndarray  # (S,) step sizes
    truth: np.ndarray  # (S, B, 4) s_{t+m}
    trace: np.ndarray  # (S, B, N) raw trace of the coarse step (outputs first)

    @property
    def naive(self) -> np.ndarray:
        return self.trace[..., :4]


def log_uniform_steps(rng: np.random.Generator, count: int, lo: int, hi: int) -> np.ndarray:
    """Integer step sizes, log-uniform on [lo, hi]."""
    return np.clip(np.rint(np.exp(rng.uniform(np.log(lo), np.log(hi), count))), lo, hi)


class FlockData:
    """Rollouts for the train / val / test splits (independent flocks, one seed each), the
    trace of the coarse step and the normalisation of states."""

    def __init__(self, traced, flocks: dict[str, int], rollout: int, burn_in: int, seed: int):
        from dirax.compile import compile_graph

        self.traced = traced  # learn.features.TracedProgram of boids_step, whole trace
        self.graph = traced.graph()
        self.step_graph = compile_graph(boids_step)
        self.burn_in = burn_in
        self.rollouts = {
            split: fine_rollout(
                initial_states(count, np.random.default_rng([seed, SPLIT_SEEDS[split]])),
                rollout,
            )
            for split, count in flocks.items()
        }
        self.normalizer = Normalizer.fit(self.rollouts["train"][:, burn_in:])

    def draw(self, split: str, m: np.ndarray, rng: np.random.Generator, shuffle: bool):
        """Examples of `split` with step sizes `m` at random flocks and times; `shuffle`
        permutes each flock's boid indices (training augmentation)."""
        rollout = self.rollouts[split]
        flocks, length = rollout.shape[:2]
        m = np.asarray(m).astype(np.int64)
        if int(m.max()) > length - 1 - self.burn_in:
            raise ValueError(f"step size {int(m.max())} exceeds the rollout of {length - 1}")
        f = rng.integers(0, flocks, len(m))
        t = self.burn_in + (rng.uniform(size=len(m)) * (length - self.burn_in - m)).astype(int)
        start, truth = rollout[f, t], rollout[f, t + m]
        if shuffle:
            both = permute(np.concatenate([start, truth], axis=-1), rng)
            start, truth = both[..., :4], both[..., 4:]
        trace = evaluate_flocks(self.graph, start, m.astype(np.float32))
        return Examples(start, m.astype(np.float32), truth, trace)

    def inputs(self, examples: Examples) -> dict[str, np.ndarray]:
        """Each model's input (S, B, n): "ours" the whitened trace, "io" (s_t, naive)."""
        norm = self.normalizer.apply
        whitened = self.traced.whitening.apply(examples.trace, self.traced.fingerprint)
        io = np.concatenate([norm(examples.start), norm(examples.naive)], axis=-1)
        return {"ours": whitened, "io": io}
