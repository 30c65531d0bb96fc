"""The sound-matching loop (dissertation §4.3): batched restarts, Adam, Pareto-rank early
termination, checkpoints.

Between `audio.matching` (which reads the target and writes the outputs) and the synth: every
restart is one row of a batch and one jitted, `jax.vmap`ped step renders all of them through
`dx.jax_function` (gradient by Aδ or plain AD), filters the branches in the frequency domain
(`filters.branch_responses`, for the FM synth), takes the §4.3.2 loss (`audio.losses`) and
applies one Adam update. The Python loop around it logs every term of every restart, stops
restarts whose Pareto rank is too high at the check iterations (`audio.select.terminate`),
drops restarts that went non-finite (saying so), writes checkpoints and shows progress.
"""

from __future__ import annotations

import dataclasses
import json
import time
import zipfile
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import optax

from dirax.audio.losses import TERMS, WINDOWS, SpectralLoss
from dirax.audio.select import TERMINATE_FRACTION, check_iterations, terminate
from dirax.errors import AudioError, check_seed  # noqa: F401 (AudioError re-used by tests)
from dirax.jax_api import jax_function
from dirax.optimize import rundir
from dirax.optimize.fit import compile_ahead, device_state, noise_seeds
from dirax.optimize.space import ParamSpace

METHODS = ("adelta", "ad")
RUNNING, TERMINATED, DROPPED = 0, 1, 2
STATUS_NAMES = {RUNNING: "finished", TERMINATED: "terminated", DROPPED: "dropped"}
BOX_MARGIN = 0.5  # optimiser box: declared range widened by this x span on each side (Eq.
# 4.3a brings out-of-range values back; the box only stops Adam from running away)


@dataclass(frozen=True)
class AudioFitConfig:
    """Settings of one synth fit (docs/audio.md, decision 13: Adam on normalised values)."""

    samples: int
    rate: int
    iters: int = 400
    restarts: int = 16
    seed: int = 0
    method: str = "adelta"
    learning_rate: float = 0.02  # Adam, in units of each parameter's declared span
    early_termination: bool = True
    terminate_fraction: float = TERMINATE_FRACTION
    checkpoint_seconds: float = 30.0
    time_limit: float | None = None
    windows: tuple[int, ...] = WINDOWS

    def validate(self) -> AudioFitConfig:
        if self.method not in METHODS:
            raise AudioError(f"--method must be one of {', '.join(METHODS)}, got {self.method!r}")
        for name in ("iters", "restarts", "samples", "rate"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
                raise AudioError(f"{name} must be a positive integer, got {value!r}")
        if not self.learning_rate > 0:
            raise AudioError(f"the learning rate must be > 0, got {self.learning_rate!r}")
        if not 0 < self.terminate_fraction <= 1:
            raise AudioError(f"terminate_fraction is in (0, 1], got {self.terminate_fraction}")
        if self.time_limit is not None and not self.time_limit > 0:
            raise AudioError(f"time_limit must be > 0 seconds, got {self.time_limit!r}")
        check_seed(self.seed)
        return self

    def to_json(self) -> dict:
        out = dataclasses.asdict(self)
        out["windows"] = list(self.windows)
        return out


class SynthModel:
    """A synth as the loop sees it: params -> (branches (B, N), their filter responses).

    For the FM synth (an `AudioProgram`) the program's two branches are filtered in the
    frequency domain and its bounded parameters pass the Eq. 4.3a clamp (plain clamp for AD);
    any other dirax program over one axis is its own single, unfiltered branch."""

    def __init__(self, synth, samples: int, method: str):
        self.synth = synth
        self.samples = samples
        self.method = method
        self.render = jax_function(synth, shape=(samples,), method=method)
        self.is_fm = hasattr(synth, "options") and hasattr(synth, "branches")

    def branches(self, params, seed):
        out = self.render(params, seed)
        return out.T if out.ndim == 2 else out[None, :]

    def clamp(self, params):
        from dirax.audio.clamp import clamp_params

        return clamp_params(params, self.synth, self.method)

    def responses(self, params):
        if not self.is_fm:
            return None
        from dirax.audio.filters import branch_responses

        options, rate = self.synth.options, self.synth.rate
        return lambda n_fft: branch_responses(params, options, rate, n_fft)

    def readout(self, params: dict) -> dict:
        """The deterministic synth (every score spread 0) with the values it plays: each
        parameter clamped into its declared range, as the forward pass clamps it."""
        specs = {spec.name: spec for spec in self.synth.params}
        clamped = {
            name: np.clip(np.asarray(value, np.float64), specs[name].lo, specs[name].hi)
            if name in specs
            else value
            for name, value in params.items()
        }
        if not self.is_fm:
            return clamped
        from dirax.audio.synth import readout

        return readout(clamped)

    def sound(self, params: dict, seed: int = 0) -> np.ndarray:
        """The audible result: the FM synth's time-domain IIR render, else the program's."""
        if self.is_fm:
            return self.synth.render(samples=self.samples, params=params, seed=seed)
        out = np.asarray(self.synth.render(shape=(self.samples,), params=params, seed=seed))
        return out if out.ndim == 1 else out.sum(axis=-1)


class Objective:
    """The batched step of a synth fit: render, loss terms, gradient, Adam, box."""

    def __init__(self, model: SynthModel, loss: SpectralLoss, config: AudioFitConfig):
        self.model, self.loss, self.config = model, loss, config
        self.space = ParamSpace.of(model.synth)
        span = np.where(
            np.isfinite(self.space.hi - self.space.lo), self.space.hi - self.space.lo, 0
        )
        lo = np.where(np.isfinite(self.space.lo), self.space.lo - BOX_MARGIN * span, -np.inf)
        hi = np.where(np.isfinite(self.space.hi), self.space.hi + BOX_MARGIN * span, np.inf)
        self.u_lo = jnp.asarray(lo / self.space.scale, jnp.float32)
        self.u_hi = jnp.asarray(hi / self.space.scale, jnp.float32)
        self.optimizer = optax.adam(config.learning_rate)
        self.evaluate = jax.jit(jax.vmap(self._terms, in_axes=(0, 0)))
        # the calibration weights are an argument, so one compiled step serves every target
        # scale and a resumed fit
        self.step = jax.jit(jax.vmap(self._step, in_axes=(0, 0, 0, 0, 0, None)))

    def params_of(self, u):
        params = self.space.to_dict(self.space.to_theta(u))
        return self.model.clamp(params)

    def _terms(self, u, seed):
        params = self.params_of(u)
        return self.loss.terms(self.model.branches(params, seed), self.model.responses(params))

    def _loss(self, u, seed, key, weights):
        params = self.params_of(u)
        branches = self.model.branches(params, seed)
        terms = self.loss.terms(branches, self.model.responses(params))
        audio = jnp.sum(branches, axis=0) if self.loss.deep is not None else None
        return self.loss.total(terms, audio, key, weights), terms

    def _step(self, u, opt_state, active, seed, key, weights):
        loss_and_grad = jax.value_and_grad(self._loss, has_aux=True)
        (value, terms), grad = loss_and_grad(u, seed, key, weights)
        updates, new_state = self.optimizer.update(grad, opt_state, u)
        new_u = jnp.clip(u + updates, self.u_lo, self.u_hi)
        finite = jnp.isfinite(value) & jnp.all(jnp.isfinite(grad)) & jnp.all(jnp.isfinite(new_u))
        keep = active & finite
        u = jnp.where(keep, new_u, u)
        opt_state = jax.tree.map(lambda a, b: jnp.where(keep, a, b), new_state, opt_state)
        return u, opt_state, value, terms, finite


HISTORY_KEYS = ("iteration", "time", "loss", "terms")


@dataclass
class LoopState:
    """Everything the loop needs to continue: saved in checkpoints, restored by --resume."""

    u: np.ndarray  # (R, n)
    init_u: np.ndarray
    opt_leaves: list
    best_u: np.ndarray  # (R, n) lowest weighted loss seen
    best_loss: np.ndarray  # (R,)
    status: np.ndarray  # (R,) RUNNING / TERMINATED / DROPPED
    stopped_at: np.ndarray  # (R,) iteration a restart stopped at (-1 running)
    clock: np.ndarray  # (R,) seconds each restart ran (batch time / running restarts)
    weights: np.ndarray  # (3,) calibration λ
    iteration: int = 0
    wall: float = 0.0
    history: dict = field(default_factory=lambda: {k: [] for k in HISTORY_KEYS})


def initial_state(objective: Objective, inits: np.ndarray) -> LoopState:
    """The restarts' first state; the loss calibrated on their initial terms (decision 12)."""
    config = objective.config
    u = objective.space.to_u(np.asarray(inits, np.float64)).astype(np.float32)
    terms = np.asarray(objective.evaluate(jnp.asarray(u), jnp.asarray(noise_seeds(config, 0))))
    weights = objective.loss.calibrate(terms).weights
    opt_state = jax.vmap(objective.optimizer.init)(jnp.asarray(u))
    r = len(u)
    return LoopState(
        u=u,
        init_u=u.copy(),
        opt_leaves=[np.asarray(x) for x in jax.tree.leaves(opt_state)],
        best_u=u.copy(),
        best_loss=np.full(r, np.inf),
        status=np.zeros(r, np.int8),
        stopped_at=np.full(r, -1, np.int64),
        clock=np.zeros(r),
        weights=np.asarray(weights, np.float32),
    )


def run_loop(objective: Objective, state: LoopState, hooks: LoopHooks) -> LoopState:
    """Advance `state` to the end of the budget (or the time limit, or until no restart
    runs). Ctrl-C (`hooks.stop_requested`) raises KeyboardInterrupt with `state` whole."""
    config = objective.config
    checks = set(check_iterations(config.iters)) if config.early_termination else set()
    u, opt_state = device_state(objective, state)
    key = jax.random.PRNGKey(config.seed)
    weights = jnp.asarray(state.weights, jnp.float32)
    step = compile_step(objective, state, hooks.log)
    last_save = time.perf_counter()
    try:
        while _goes_on(state, config, hooks):
            running = state.status == RUNNING
            seeds = jnp.asarray(noise_seeds(config, state.iteration))
            keys = jax.random.split(jax.random.fold_in(key, state.iteration), config.restarts)
            start = time.perf_counter()
            u_before = u
            u, opt_state, loss, terms, finite = step(
                u, opt_state, jnp.asarray(running), seeds, keys, weights
            )
            loss, terms, finite = np.asarray(loss), np.asarray(terms), np.asarray(finite)
            _record(state, np.asarray(u_before), loss, terms, finite, running, start, hooks)
            if state.iteration in checks:
                _early_termination(state, terms, config, hooks)
            state.iteration += 1
            hooks.progress(state, loss)
            if hooks.checkpoint and time.perf_counter() - last_save > config.checkpoint_seconds:
                _sync(state, u, opt_state)
                hooks.checkpoint(state)
                last_save = time.perf_counter()
    finally:
        _sync(state, u, opt_state)
    return state


def compile_step(objective: Objective, state: LoopState, log=None):
    """The batched step compiled ahead of the loop and run once (`optimize.fit.compile_ahead`),
    so no iteration's clock includes XLA or the first run's allocations."""
    r = objective.config.restarts
    u, opt_state = device_state(objective, state)
    example = (
        u,
        opt_state,
        jnp.ones(r, dtype=bool),
        jnp.zeros(r, jnp.uint32),
        jax.random.split(jax.random.PRNGKey(0), r),
        jnp.ones(len(TERMS), jnp.float32),
    )
    start = time.perf_counter()
    compiled = compile_ahead(objective.step, example)
    if log is not None:
        log(f"compiled the batched step in {time.perf_counter() - start:.1f} s")
    return compiled


@dataclass
class LoopHooks:
    """What the loop reports to: progress(state, loss), log(message), checkpoint(state),
    stop_requested() (checked between iterations)."""

    progress: Callable[[LoopState, np.ndarray], None] = lambda state, loss: None
    log: Callable[[str], None] = lambda message: None
    checkpoint: Callable[[LoopState], object] | None = None
    stop_requested: Callable[[], bool] = lambda: False


def _sync(state: LoopState, u, opt_state) -> None:
    state.u = np.asarray(u)
    state.opt_leaves = [np.asarray(x) for x in jax.tree.leaves(opt_state)]


def _goes_on(state: LoopState, config: AudioFitConfig, hooks: LoopHooks) -> bool:
    if state.iteration >= config.iters:
        return False
    if config.time_limit is not None and state.wall >= config.time_limit:
        return False
    if hooks.stop_requested():
        raise KeyboardInterrupt
    return bool((state.status == RUNNING).any())


def _record(state, u_before, loss, terms, finite, running, start, hooks) -> None:
    """Bests, non-finite drops, clocks and the history row of one iteration."""
    elapsed = time.perf_counter() - start
    state.wall += elapsed
    state.clock[running] += elapsed / max(1, int(running.sum()))
    bad = running & ~finite
    for r in np.flatnonzero(bad):
        hooks.log(
            f"restart {r} dropped at iteration {state.iteration}: its loss or gradient is not "
            "finite (NaN/Inf); its best result so far is kept, the other restarts go on"
        )
    state.status[bad] = DROPPED
    state.stopped_at[bad] = state.iteration
    better = running & finite & (loss < state.best_loss)
    state.best_loss[better] = loss[better]
    state.best_u[better] = u_before[better]  # the loss was taken at the step's input
    recorded = np.where(running & finite, loss, np.nan)
    state.history["iteration"].append(state.iteration)
    state.history["time"].append(state.clock.copy())
    state.history["loss"].append(recorded.astype(np.float32))
    masked = np.where((running & finite)[:, None, None], terms, np.nan)
    state.history["terms"].append(masked.astype(np.float32))


def _early_termination(state: LoopState, terms, config: AudioFitConfig, hooks) -> None:
    """Pareto-rank check (§4.3.3) over the running restarts' three term sums."""
    running = state.status == RUNNING
    stop = terminate(terms.sum(axis=-1), running, config.terminate_fraction)
    if stop.any():
        state.status[stop] = TERMINATED
        state.stopped_at[stop] = state.iteration
        hooks.log(
            f"iteration {state.iteration}: stopped restarts {np.flatnonzero(stop).tolist()} "
            f"(Pareto rank above ceil({config.terminate_fraction:g} x the highest rank))"
        )


def history_arrays(state: LoopState) -> dict[str, np.ndarray]:
    """The history as arrays: iteration (I,), time and loss (I, R), terms (I, R, 3, W)."""
    h = state.history
    if not h["iteration"]:
        return {
            "iteration": np.zeros(0, np.int64),
            "time": np.zeros((0, len(state.u))),
            "loss": np.zeros((0, len(state.u))),
            "terms": np.zeros((0, len(state.u), 3, 0)),
        }
    return {k: np.asarray(h[k]) for k in HISTORY_KEYS}


# --- checkpoints: one .npz, written atomically, checked on resume ----------------------------

CHECKPOINT = "checkpoint.npz"
FORMAT = 1
_ARRAYS = ("u", "init_u", "best_u", "best_loss", "status", "stopped_at", "clock", "weights")


def save_checkpoint(directory, state: LoopState, fingerprint: dict) -> Path:
    """directory/checkpoint.npz via `rundir.atomic_write`, so a kill never leaves half a file."""
    directory = Path(directory)
    rundir.before_write(directory)  # a --force claim moves the earlier run aside now
    directory.mkdir(parents=True, exist_ok=True)
    arrays = {name: getattr(state, name) for name in _ARRAYS}
    arrays.update({f"opt_{i}": leaf for i, leaf in enumerate(state.opt_leaves)})
    for name, values in history_arrays(state).items():
        arrays[f"history_{name}"] = values
    meta = {
        "format": FORMAT,
        "fingerprint": fingerprint,
        "opt_leaves": len(state.opt_leaves),
        "iteration": state.iteration,
        "wall": state.wall,
    }
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    return rundir.atomic_write(
        directory / CHECKPOINT,
        lambda handle: np.savez(handle, **arrays),
        note="; the previous checkpoint there, if any, is unchanged",
    )


def load_checkpoint(directory, fingerprint: dict) -> LoopState:
    """The state in directory/checkpoint.npz; AudioError when missing, corrupt or written by
    another fit (synth, target, method, restarts, seed), the file left untouched."""
    path = Path(directory) / CHECKPOINT
    if not path.is_file():
        raise AudioError(
            f"--resume {directory}: no {CHECKPOINT} there; start with --out {directory}"
        )
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
        meta = json.loads(bytes(arrays["meta"]).decode())
        saved = meta["fingerprint"]
        state = LoopState(
            **{name: arrays[name] for name in _ARRAYS},
            opt_leaves=[arrays[f"opt_{i}"] for i in range(meta["opt_leaves"])],
            iteration=int(meta["iteration"]),
            wall=float(meta["wall"]),
        )
        state.history = {k: list(arrays[f"history_{k}"]) for k in HISTORY_KEYS}
    # an empty file (EOFError) or one cut off mid-write (BadZipFile, zlib.error) too
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, zlib.error) as error:
        raise AudioError(
            f"{path} is corrupt ({type(error).__name__}: {error}); it was left untouched. "
            "Delete it, or fit into another --out folder"
        ) from None
    different = sorted(k for k in fingerprint if saved.get(k) != fingerprint[k])
    if different:
        detail = ", ".join(
            f"{k}: saved {saved.get(k)!r}, now {fingerprint[k]!r}" for k in different
        )
        raise AudioError(
            f"{path} was written by a different fit ({detail}); resume with the same settings "
            "or fit into another --out folder"
        )
    return state


__all__ = [
    "METHODS",
    "AudioFitConfig",
    "LoopHooks",
    "LoopState",
    "Objective",
    "SynthModel",
    "TERMS",
    "history_arrays",
    "initial_state",
    "load_checkpoint",
    "run_loop",
    "save_checkpoint",
]
