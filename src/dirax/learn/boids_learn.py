"""`dirax learn boids`: correcting a coarse boids step from its trace (ch. 6 §6.5.5.1, §12 B3).

Sits on top of `dirax.learn`: `learn_boids(out, config)` makes the rollouts and the trace of
the coarse step (`boids_data`), fits the whitening on training traces, trains the trace model
("ours", K = 48) and the I/O baseline (K matched to its weight count, §3.2) side by side on
the same batches (`boids_net`), validates every `eval_every` steps (the model kept is the one
with the lowest validation loss), checkpoints (`checkpoint`, resumable), and at the end
measures the single-step error of ours, I/O and the naive coarse step at each evaluation m:

    error(m) = mean over test examples, boids and the 4 components of
               (normalised prediction − normalised s_{t+m})²

and writes summary.json and curves.png (error against m).

Batches: the trace of a flock is 40 x ~1400 floats, so examples are traced as they are
needed into a pool of `pool` examples; every step replaces the `refresh` oldest with fresh
ones (new states, new m, new permutations) and trains on `batch` drawn from the pool.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np

from dirax.errors import LearnError
from dirax.learn import checkpoint
from dirax.learn.boids import BOIDS, boids_step
from dirax.learn.boids_data import FlockData, log_uniform_steps
from dirax.learn.boids_net import (
    BoidsRun,
    boids_weight_count,
    new_boids_run,
    predict_boids,
    train_boids_step,
)
from dirax.learn.network import WIDTH, matched_width
from dirax.learn.train import optimizer_arrays, restore
from dirax.optimize import rundir

WHITENING_FILE = "whitening.npz"
EVAL_STEPS = (16, 20, 32, 48, 64, 96, 128)
MODELS = ("ours", "io")


@dataclass(frozen=True)
class BoidsConfig:
    steps: int = 1200
    batch: int = 32
    seed: int = 0
    train_flocks: int = 16
    val_flocks: int = 4
    test_flocks: int = 8
    rollout: int = 1000  # fine steps per flock
    burn_in: int = 100  # fine steps skipped at the start (the flock forming)
    m_lo: int = 20
    m_hi: int = 64
    eval_steps: tuple[int, ...] = EVAL_STEPS
    test_examples: int = 256  # per evaluated m
    val_examples: int = 256
    whitening_examples: int = 256
    pool: int = 1024
    refresh: int = 16
    eval_every: int = 100
    learning_rate: float = 1e-3
    resume: bool = False

    def check(self) -> None:
        """Refuse settings that cannot run, naming the option (LearnError)."""
        for name in (
            "steps", "batch", "train_flocks", "val_flocks", "test_flocks", "rollout",
            "test_examples", "val_examples", "whitening_examples", "pool", "refresh",
            "eval_every", "m_lo",
        ):  # fmt: skip
            if getattr(self, name) < 1:
                raise LearnError(f"{_flag(name)} must be at least 1, got {getattr(self, name)}")
        if self.burn_in < 0:
            raise LearnError(f"--burn-in must be at least 0, got {self.burn_in}")
        if self.m_hi < self.m_lo:
            raise LearnError(f"--m-hi ({self.m_hi}) must not be below --m-lo ({self.m_lo})")
        if not self.eval_steps or min(self.eval_steps) < 1:
            raise LearnError(f"evaluation step sizes must be at least 1, got {self.eval_steps}")
        longest = max(self.m_hi, *self.eval_steps)
        if self.rollout - self.burn_in <= longest:
            raise LearnError(
                f"--rollout {self.rollout} fine steps minus --burn-in {self.burn_in} must exceed "
                f"the longest step size, {longest} (the ground truth of a step of size m is m "
                f"fine steps later): give --rollout {self.burn_in + longest + 1} or more"
            )
        if self.batch > self.pool or self.refresh > self.pool:
            raise LearnError(
                f"--batch ({self.batch}) and --refresh ({self.refresh}) must not exceed --pool "
                f"({self.pool}), the examples kept to draw batches from"
            )

    def data_layout(self) -> dict:
        """What the data depends on: a checkpoint must have been trained on the same."""
        keys = ("seed", "train_flocks", "val_flocks", "rollout", "burn_in", "m_lo", "m_hi")
        return {"boids": BOIDS, **{k: getattr(self, k) for k in keys}}


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


@dataclass
class BoidsSession:
    data: FlockData
    runs: dict[str, BoidsRun]
    config: BoidsConfig
    out: Path
    step: int = 0
    pool: dict[str, np.ndarray] = field(default_factory=dict)


def _widths(n_trace: int) -> dict[str, tuple[int, int]]:
    """(inputs, K) per model: the trace model K = 48, I/O matched to its weight count."""
    return {"ours": (n_trace, WIDTH), "io": (8, matched_width(n_trace, 8))}


def _expected(traced, config: BoidsConfig) -> dict:
    return {
        "program": boids_step.name,
        "program_fingerprint": checkpoint.program_fingerprint(boids_step),
        "features": "trace",
        "layout_fingerprint": traced.fingerprint,
        "size": config.data_layout(),
        "widths": {n: list(w) for n, w in _widths(len(traced)).items()},
    }


def start(out: Path, config: BoidsConfig, progress=None) -> BoidsSession:
    """The run's session; `out` is claimed by the caller (`rundir.claim`)."""
    from dirax.learn.features import trace

    config.check()
    traced = trace(boids_step, target=None)  # §6.5.5.1 logs every value of the trace
    expected = _expected(traced, config)
    loaded = checkpoint.load(out, expected) if config.resume else None  # refused before work
    if config.resume and (out / WHITENING_FILE).is_file():
        traced.load_whitening(out / WHITENING_FILE)
    flocks = {"train": config.train_flocks, "val": config.val_flocks, "test": config.test_flocks}
    data = FlockData(traced, flocks, config.rollout, config.burn_in, config.seed)
    widths = _widths(len(traced))
    runs = {
        name: new_boids_run(name, BOIDS, *widths[name], config.seed, config.learning_rate)
        for name in MODELS
    }
    session = BoidsSession(data, runs, config, out)
    if traced.whitening is None:
        _fit_whitening(session)
    if loaded is not None:
        _restore(session, *loaded)
    return session


def _fit_whitening(session: BoidsSession) -> None:
    """§6.3.3 statistics from the traces of training examples, saved next to the model."""
    config = session.config
    rng = np.random.default_rng([config.seed, 99])
    m = log_uniform_steps(rng, config.whitening_examples, config.m_lo, config.m_hi)
    raw = session.data.draw("train", m, rng, shuffle=True).trace
    whitening = session.data.traced.fit_whitening([raw])
    rundir.atomic_write(session.out / WHITENING_FILE, whitening.save)


def _model_arrays(run: BoidsRun) -> dict[str, dict[str, np.ndarray]]:
    from dirax.learn.network import state_arrays

    return {
        "params": state_arrays(run.model),
        "best": run.best,
        "opt": optimizer_arrays(cast(Any, run)),
    }


def _restore(session: BoidsSession, meta: dict, arrays: dict) -> None:
    for name, run in session.runs.items():
        parts: dict[str, dict[str, np.ndarray]] = {"params": {}, "best": {}, "opt": {}}
        for key, value in arrays.items():
            prefix, model, leaf = key.split("/", 2)
            if model == name:
                parts[prefix][leaf] = value
        restore(cast(Any, run), parts["params"], parts["best"], parts["opt"])
        info = meta["models"][name]
        run.curve = [(int(s), float(v)) for s, v in info["curve"]]
        run.best_loss, run.best_step = info["best_loss"], info["best_step"]
    session.step = int(meta["step"])


def save(session: BoidsSession) -> None:
    """The checkpoint: every model's parameters, best parameters and Adam state, the step."""
    arrays = {
        f"{prefix}/{name}/{leaf}": value
        for name, run in session.runs.items()
        for prefix, values in _model_arrays(run).items()
        for leaf, value in values.items()
    }
    models = {
        name: {"curve": run.curve, "best_loss": run.best_loss, "best_step": run.best_step}
        for name, run in session.runs.items()
    }
    meta = {**_expected(session.data.traced, session.config), "step": session.step}
    checkpoint.save(session.out, {**meta, "seed": session.config.seed, "models": models}, arrays)


# --- training and evaluation ----------------------------------------------------------------


def _normalised(session: BoidsSession, examples) -> tuple[dict, np.ndarray, np.ndarray]:
    """(inputs per model, normalised naive states, normalised ground truth)."""
    norm = session.data.normalizer.apply
    return session.data.inputs(examples), norm(examples.naive), norm(examples.truth)


def _fresh(session: BoidsSession, count: int, stream: tuple[int, ...]):
    config = session.config
    rng = np.random.default_rng([config.seed, *stream])
    m = log_uniform_steps(rng, count, config.m_lo, config.m_hi)
    return _normalised(session, session.data.draw("train", m, rng, shuffle=True))


def _refill(session: BoidsSession) -> None:
    """Replace the `refresh` oldest pool examples (the whole pool when it is empty)."""
    config, pool = session.config, session.pool
    if not pool:
        inputs, naive, truth = _fresh(session, config.pool, (8, session.step))
        pool.update(inputs, naive=naive, truth=truth)
        return
    inputs, naive, truth = _fresh(session, config.refresh, (7, session.step))
    at = (session.step * config.refresh + np.arange(config.refresh)) % config.pool
    for key, value in {**inputs, "naive": naive, "truth": truth}.items():
        pool[key][at] = value


def validation_set(session: BoidsSession):
    config = session.config
    rng = np.random.default_rng([config.seed, 11])
    m = log_uniform_steps(rng, config.val_examples, config.m_lo, config.m_hi)
    return _normalised(session, session.data.draw("val", m, rng, shuffle=False))


def validate(session: BoidsSession, val) -> None:
    inputs, naive, truth = val
    for name, run in session.runs.items():
        loss = float(np.mean((predict_boids(run, inputs[name], naive) - truth) ** 2))
        run.record(session.step, loss)


def train(session: BoidsSession, progress=None) -> None:
    """Train both models up to config.steps on the same batches, validating and checkpointing
    every eval_every steps."""
    config = session.config
    val = validation_set(session)
    if session.step == 0 and not any(r.curve for r in session.runs.values()):
        validate(session, val)
    while session.step < config.steps:
        _refill(session)
        pick = np.random.default_rng([config.seed, 5, session.step]).choice(
            config.pool, config.batch, replace=False
        )
        naive, truth = session.pool["naive"][pick], session.pool["truth"][pick]
        losses = {
            name: train_boids_step(run, session.pool[name][pick], naive, truth)
            for name, run in session.runs.items()
        }
        session.step += 1
        if session.step % config.eval_every == 0 or session.step == config.steps:
            validate(session, val)
            save(session)
        if progress is not None:
            progress(session.step, losses)
    if not (session.out / checkpoint.CHECKPOINT).exists():
        save(session)


def evaluate(session: BoidsSession) -> dict[str, dict[str, float]]:
    """Per evaluated m: the test error of the best-validation ours and I/O and of naive."""
    from dirax.learn.network import load_state_arrays

    for run in session.runs.values():
        if run.best:
            load_state_arrays(run.model, run.best)
    config, errors = session.config, {}
    for m in config.eval_steps:
        rng = np.random.default_rng([config.seed, 13, m])
        sizes = np.full(config.test_examples, m)
        inputs, naive, truth = _normalised(session, session.data.draw("test", sizes, rng, False))
        row = {"naive": float(np.mean((naive - truth) ** 2))}
        for name, run in session.runs.items():
            row[name] = float(np.mean((predict_boids(run, inputs[name], naive) - truth) ** 2))
        errors[str(m)] = row
    return errors


def ranking(errors: dict, config: BoidsConfig) -> dict:
    """The §12 B3 checks on the measured errors."""
    inside = [m for m in config.eval_steps if config.m_lo <= m <= config.m_hi]
    outside = [m for m in config.eval_steps if m not in inside]
    ordered = [errors[str(m)]["ours"] < errors[str(m)]["io"] < errors[str(m)]["naive"]
               for m in inside]  # fmt: skip
    mean = {k: float(np.mean([errors[str(m)][k] for m in inside])) for k in ("ours", "io")}
    return {
        "ours < io < naive at every m in the training range": bool(inside) and all(ordered),
        "ours < io outside the training range": all(
            errors[str(m)]["ours"] < errors[str(m)]["io"] for m in outside
        ),
        "mean ours / io over the training range": mean["ours"] / mean["io"],
    }


def learn_boids(out, config: BoidsConfig, progress=None) -> dict:
    """Train, evaluate and write summary.json and curves.png into `out`."""
    from dirax.learn.boids_report import write_boids_curves
    from dirax.learn.report import write_summary

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)  # (a --force run's old files go at its first write)
    session = start(out, config)
    train(session, progress)
    errors = evaluate(session)
    summary: dict = {"errors": errors, "checks": ranking(errors, config)}
    for name, run in session.runs.items():
        summary[name] = {
            "weights": boids_weight_count(BOIDS, run.n_in, run.k),
            "inputs": run.n_in,
            "k": run.k,
            "best_step": run.best_step,
            "best_val_loss": run.best_loss,
        }
    summary["run"] = {
        "program": boids_step.name,
        "channels": len(session.data.traced),
        "stages": [list(s) for s in session.data.traced.layout.stages],
        "steps": session.step,
        "error": "mean squared error of the state normalised per position / velocity",
        "normalizer": session.data.normalizer.as_dict(),
        "config": asdict(config),
    }
    write_summary(out, summary)
    write_boids_curves(out, errors, (config.m_lo, config.m_hi))
    return summary
