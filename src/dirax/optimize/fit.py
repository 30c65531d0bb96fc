"""Shader fitting (dissertation §3.3-3.4): find the parameters that draw a target picture.

The top of the pipeline for `dirax fit` and `dx.fit`. A program is resampled to the render
size, given random variables on its Dirac parameters, and its parameters flattened into a
normalised vector (`space.ParamSpace`). Every restart is one row of a batch: one jitted,
`jax.vmap`ped step renders all restarts, takes the gradient of the multi-scale loss by the
chosen method (Aδ through `jax_function`, or FD/SPSA from batched renders) and applies one
Adam update, projected into the parameter ranges. The Python loop around it walks the stage
schedule of `loss`, tracks each restart's best parameters, freezes restarts that stalled or
went non-finite, writes checkpoints and shows progress. `FitResult` holds what came out.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Protocol

import jax
import jax.numpy as jnp
import numpy as np
import optax

from dirax.analysis import dirac_params
from dirax.errors import FitError, check_seed
from dirax.gradients import ASSIGNMENTS
from dirax.jax_api import jax_function
from dirax.optimize.channels import match_channels
from dirax.optimize.loss import MultiscaleLoss, stage_length, stage_weights
from dirax.optimize.space import ParamSpace, resampled
from dirax.random_variables import SCALE_SUFFIX, with_random_variables

METHODS = ("adelta", "ad", "fd", "spsa")
SCHEDULES = ("constant", "cosine")


@dataclass(frozen=True)
class FitConfig:
    """Settings of one fit. Defaults follow the dissertation's protocol (§3.4.1)."""

    size: tuple[int, int]  # render (width, height)
    iters: int = 2000  # iteration budget per restart
    restarts: int = 16
    seed: int = 0
    method: str = "adelta"
    random_variables: bool = True  # jitter Dirac parameters, learn the scales (§3.3)
    learning_rate: float = 0.01  # Adam, in normalised units (theta / range)
    schedule: str = "constant"  # or "cosine": decay to 1% of the rate over the budget
    alternations: int = 5  # walks from the coarsest term to all terms
    fd_step: float = 1e-2  # FD/SPSA step, normalised units
    spsa_samples: int = 1  # SPSA directions per iteration
    stall_stages: int | None = None  # stop a restart after this many stages without a new
    # best (default: one alternation)
    checkpoint_seconds: float = 30.0
    multiscale: bool = True  # False: plain full-resolution L2 throughout ("vanilla")
    time_limit: float | None = None  # stop once the loop has run this many seconds
    result_supersample: int = 4  # samples per pixel and axis of the final result picture
    assignment: str = "average"  # Aδ: which pixel keeps an edge's jump (transforms.adelta)

    def validate(self) -> FitConfig:
        if self.method not in METHODS:
            raise FitError(f"--method must be one of {', '.join(METHODS)}, got {self.method!r}")
        if self.schedule not in SCHEDULES:
            raise FitError(f"the schedule must be one of {SCHEDULES}, got {self.schedule!r}")
        if self.assignment not in ASSIGNMENTS:
            raise FitError(f"assignment must be one of {ASSIGNMENTS}, got {self.assignment!r}")
        for name in ("iters", "restarts", "alternations", "spsa_samples", "result_supersample"):
            value = getattr(self, name)
            if not isinstance(value, (int, np.integer)) or value < 1:
                raise FitError(f"{name} must be a positive integer, got {value!r}")
        if self.time_limit is not None and not self.time_limit > 0:
            raise FitError(f"time_limit must be > 0 seconds, got {self.time_limit!r}")
        if not self.learning_rate > 0 or not self.fd_step > 0:
            raise FitError("the learning rate and the FD/SPSA step must be > 0")
        check_seed(self.seed)
        return self

    def to_json(self) -> dict:
        out = dataclasses.asdict(self)
        out["size"] = list(self.size)
        return out


def fit_model(program, config: FitConfig):
    """(resampled program, the program optimised: with random variables when asked)."""
    view = resampled(program, config.size)
    if not config.random_variables or not dirac_params(view.graph):
        return view, view
    exclude = program.raymarch_params
    return view, with_random_variables(view, scale=1.0, exclude=exclude)


class Objective:
    """The batched step of a fit: render, loss, gradient by `method`, Adam, projection.
    `target` is (H, W, 3), or (H, W, 4) straight RGBA for a vec4 model; `match`
    (`channels.match_channels`) says what of it the model's output is compared with."""

    def __init__(self, model, target, config: FitConfig):
        self.config = config
        self.space = ParamSpace.of(model)
        self.match = match_channels(model.output_size, target)
        self.loss = MultiscaleLoss(self.match.target)
        width, height = config.size
        method = config.method if config.method in ("adelta", "ad") else "ad"
        self.render = jax_function(
            model, width, height, method=method, assignment=config.assignment
        )
        self.u_lo = jnp.asarray(self.space.lo / self.space.scale, jnp.float32)
        self.u_hi = jnp.asarray(self.space.hi / self.space.scale, jnp.float32)
        schedule = config.learning_rate
        if config.schedule == "cosine":
            schedule = optax.cosine_decay_schedule(config.learning_rate, config.iters, 0.01)
        self.optimizer = optax.adam(schedule)
        # noise scales of random variables: zeroed to judge a restart by its clean picture
        self.noise = jnp.asarray([n.endswith(SCALE_SUFFIX) for n in self.space.names])
        self.has_noise = bool(np.any(np.asarray(self.noise)))
        self.step = jax.jit(jax.vmap(self._step, in_axes=(0, 0, 0, None, 0, 0)))
        self.evaluate = jax.jit(jax.vmap(self._evaluate, in_axes=(0, None, 0)))

    def image(self, u, seed):
        """The image the loss compares (`match.compared` of the model's render)."""
        theta = self.space.to_theta(u)
        return self.match.compared(self.render(self.space.to_dict(theta), seed))

    def _evaluate(self, u, weights, seed):
        terms = self.loss.terms(self.image(u, seed))
        return jnp.dot(terms, weights), terms[-1]

    def _gradient(self, u, weights, seed, key):
        method, h = self.config.method, self.config.fd_step
        if method in ("adelta", "ad"):
            return jax.value_and_grad(self._evaluate, has_aux=True)(u, weights, seed)
        value = self._evaluate(u, weights, seed)
        if method == "fd":
            directions = jnp.eye(u.shape[0], dtype=u.dtype)
        else:  # SPSA: random +-1 directions
            shape = (self.config.spsa_samples, u.shape[0])
            directions = jax.random.rademacher(key, shape, dtype=u.dtype)
        both = jnp.concatenate([u + h * directions, u - h * directions])
        losses, _ = jax.lax.map(lambda v: self._evaluate(v, weights, seed), both)
        n = directions.shape[0]
        slopes = (losses[:n] - losses[n:]) / (2 * h)
        grad = slopes @ directions if method == "fd" else slopes @ directions / n
        return value, grad

    def _clean_mse(self, u, seed):
        """Full-resolution MSE of u rendered without random-variable noise (scales 0)."""
        return self.loss.terms(self.image(jnp.where(self.noise, 0.0, u), seed))[-1]

    def _step(self, u, opt_state, active, weights, seed, key):
        (loss, noisy), grad = self._gradient(u, weights, seed, key)
        # one extra forward render (~1/80 of an Aδ step) so that bests and successes are
        # judged on the picture the fit returns, not on a noisy one (the dissertation records
        # the noisy error; with large noise scales that makes the success threshold vacuous)
        mse = self._clean_mse(u, seed) if self.has_noise else noisy
        updates, new_state = self.optimizer.update(grad, opt_state, u)
        new_u = jnp.clip(u + updates, self.u_lo, self.u_hi)
        finite = jnp.isfinite(loss) & jnp.all(jnp.isfinite(grad)) & jnp.all(jnp.isfinite(new_u))
        keep = active & finite
        u = jnp.where(keep, new_u, u)
        opt_state = jax.tree.map(lambda a, b: jnp.where(keep, a, b), new_state, opt_state)
        return u, opt_state, loss, mse, noisy, finite


@dataclass
class FitState:
    """Everything the loop needs to continue: saved in checkpoints, restored by --resume."""

    u: np.ndarray  # (R, n) current normalised parameters
    init_u: np.ndarray  # (R, n) where each restart started
    opt_leaves: list  # Adam state, flattened
    best_u: np.ndarray  # (R, n) best parameters seen (by clean full-resolution MSE)
    best_mse: np.ndarray  # (R,)
    status: np.ndarray  # (R,) 0 running, 1 stalled, 2 dropped (non-finite)
    stale_stages: np.ndarray  # (R,) stages in a row without a new best
    clock: np.ndarray  # (R,) seconds each restart has run (batch time / running restarts)
    iteration: int = 0
    stage_index: int = 0  # over all alternations: alternation * n_terms + stage
    stage_iter: int = 0
    stage_best: np.ndarray | None = None  # (R,) best staged loss in the current stage
    stage_since: int = 0  # iterations since any running restart improved its stage best
    improved_in_stage: np.ndarray | None = None
    wall: float = 0.0
    history: dict = field(default_factory=lambda: {k: [] for k in HISTORY_KEYS})

    RUNNING, STALLED, DROPPED = 0, 1, 2


HISTORY_KEYS: tuple[str, ...]  # typed here: FitState's history default (above) reads it
HISTORY_KEYS = ("iteration", "stage", "time", "loss", "mse", "noisy_mse", "running")


def initial_state(objective: Objective, inits: np.ndarray) -> FitState:
    u = objective.space.to_u(inits).astype(np.float32)
    opt_state = jax.vmap(objective.optimizer.init)(jnp.asarray(u))
    r = len(u)
    return FitState(
        u=u,
        init_u=u.copy(),
        opt_leaves=[np.asarray(x) for x in jax.tree.leaves(opt_state)],
        best_u=u.copy(),
        best_mse=np.full(r, np.inf),
        status=np.zeros(r, dtype=np.int8),
        stale_stages=np.zeros(r, dtype=np.int32),
        clock=np.zeros(r),
        stage_best=np.full(r, np.inf),
        improved_in_stage=np.zeros(r, dtype=bool),
    )


class SeededRun(Protocol):
    """What `noise_seeds` reads of a fit's config (`FitConfig`, the audio fit's too)."""

    @property
    def seed(self) -> int: ...

    @property
    def restarts(self) -> int: ...


class BatchState(Protocol):
    """What `device_state` reads of a loop's state (`FitState`, the audio loop's too)."""

    u: np.ndarray
    opt_leaves: list


class HasOptimizer(Protocol):
    """An objective with an optax optimizer (`Objective`, the audio one too)."""

    optimizer: optax.GradientTransformation


def noise_seeds(config: SeededRun, iteration: int) -> np.ndarray:
    """A fresh random-variable seed per (restart, iteration), reproducible from the seed."""
    base = (config.seed * 1_000_003 + iteration * config.restarts) % 2**32
    return ((base + np.arange(config.restarts)) % 2**32).astype(np.uint32)


@dataclass(frozen=True)
class LoopSchedule:
    """The loop's stage schedule (`loss.stage_length`): iterations per stage, how long a
    stage may go without any improvement, how many stages in all, the stall limit."""

    n_terms: int
    length: int
    patience: int
    total_stages: int
    stall_limit: int

    @classmethod
    def of(cls, config: FitConfig, n_terms: int) -> LoopSchedule:
        length = stage_length(config.iters, n_terms, config.alternations)
        return cls(
            n_terms=n_terms,
            length=length,
            patience=max(1, length // 4),
            total_stages=config.alternations * n_terms,
            stall_limit=config.stall_stages or n_terms,
        )


class _DeviceState:
    """The batch's (u, Adam state) on the device while the loop runs; `sync` copies them
    back into the FitState (for checkpoints and on the way out)."""

    def __init__(self, objective: Objective, state: FitState):
        self.u, self.opt_state = device_state(objective, state)

    def sync(self, state: FitState) -> None:
        state.u = np.asarray(self.u)
        state.opt_leaves = [np.asarray(x) for x in jax.tree.leaves(self.opt_state)]


def run_loop(
    objective: Objective,
    state: FitState,
    progress=None,
    checkpoint=None,
    log=None,
    stop_requested=lambda: False,
    step=None,
):
    """Advance `state` to the end of the budget. `progress(state, loss, mse)` is called per
    iteration, `checkpoint(state)` every `checkpoint_seconds`, `log(message)` on events.
    When `stop_requested()` turns true (checked between iterations, so the state is always
    whole) the loop raises KeyboardInterrupt with `state` synced. `step` is the compiled step
    (`compile_step`), compiled here when not given."""
    config = objective.config
    schedule = LoopSchedule.of(config, objective.loss.n_terms)
    device = _DeviceState(objective, state)
    key = jax.random.PRNGKey(config.seed)
    step = step or compile_step(objective, state, log)
    last_save = time.perf_counter()
    try:
        while _goes_on(state, schedule, config, stop_requested):
            loss, mse = _iteration(step, device, state, schedule, config, key, log)
            if progress:
                progress(state, loss, mse)
            if checkpoint and time.perf_counter() - last_save > config.checkpoint_seconds:
                device.sync(state)
                checkpoint(state)
                last_save = time.perf_counter()
    finally:
        device.sync(state)
    return state


def _goes_on(state: FitState, schedule: LoopSchedule, config: FitConfig, stop_requested):
    """Whether the loop runs another iteration: budget, time limit, Ctrl-C, restarts left."""
    if state.stage_index >= schedule.total_stages or state.iteration >= config.iters:
        return False
    if config.time_limit is not None and state.wall >= config.time_limit:
        return False
    if stop_requested():
        raise KeyboardInterrupt
    return bool((state.status == FitState.RUNNING).any())


def _iteration(step, device: _DeviceState, state, schedule: LoopSchedule, config, key, log):
    """One batched step of the running restarts and its book-keeping; (loss, clean MSE)."""
    n_terms = schedule.n_terms
    running = state.status == FitState.RUNNING
    stage = state.stage_index % n_terms if config.multiscale else n_terms - 1
    weights = jnp.asarray(stage_weights(stage, n_terms, only=not config.multiscale))
    seeds = jnp.asarray(noise_seeds(config, state.iteration))
    keys = jax.random.split(jax.random.fold_in(key, state.iteration), config.restarts)
    u_before = device.u
    start = time.perf_counter()
    device.u, device.opt_state, loss, mse, noisy, finite = step(
        device.u, device.opt_state, jnp.asarray(running), weights, seeds, keys
    )
    loss, mse, finite = np.asarray(loss), np.asarray(mse), np.asarray(finite)
    noisy = np.asarray(noisy)
    elapsed = time.perf_counter() - start
    _record(state, u_before, (loss, mse, noisy), finite, running, elapsed, log)
    state.iteration += 1
    state.stage_iter += 1
    if state.stage_iter >= schedule.length or state.stage_since >= schedule.patience:
        # the first walk from coarse to fine may not lower the sharp error: no stalls
        stall_limit = schedule.stall_limit if state.stage_index >= n_terms else None
        _end_stage(state, stall_limit, log)
    return loss, mse


def device_state(objective: HasOptimizer, state: BatchState):
    """(u, Adam state) of `state` as device arrays, the Adam state rebuilt from its leaves."""
    treedef = jax.tree.structure(jax.vmap(objective.optimizer.init)(jnp.asarray(state.u)))
    opt_state = jax.tree.unflatten(treedef, [jnp.asarray(x) for x in state.opt_leaves])
    return jnp.asarray(state.u), opt_state


def compile_step(objective: Objective, state: FitState, log=None):
    """The batched step compiled ahead of the loop, so no iteration's time includes XLA."""
    config = objective.config
    n_terms = objective.loss.n_terms
    u, opt_state = device_state(objective, state)
    start = time.perf_counter()
    example = (
        u,
        opt_state,
        jnp.ones(config.restarts, dtype=bool),
        jnp.zeros(n_terms, jnp.float32),
        jnp.zeros(config.restarts, jnp.uint32),
        jax.random.split(jax.random.PRNGKey(0), config.restarts),
    )
    compiled = compile_ahead(objective.step, example)
    if log:
        log(f"compiled the batched step in {time.perf_counter() - start:.1f} s")
    return compiled


def compile_ahead(step, example: tuple):
    """`step` (a jitted function) compiled for `example`'s shapes and run once on it, so
    neither XLA nor the first run's allocations land on an iteration's clock."""
    compiled = step.lower(*example).compile()
    jax.block_until_ready(compiled(*example))
    return compiled


def _record(state, u_before, values, finite, running, elapsed, log):
    """Book-keeping after one batched step: clocks, bests, dropped restarts, history.
    `values` = (staged loss, clean MSE, noisy MSE) per restart, of the parameters before the
    update."""
    loss, mse, noisy = values
    share = elapsed / max(1, running.sum())
    state.clock[running] += share
    state.wall += elapsed
    newly_bad = running & ~finite
    if newly_bad.any():
        state.status[newly_bad] = FitState.DROPPED
        if log:
            for r in np.flatnonzero(newly_bad):
                log(
                    f"restart {r}: non-finite loss or gradient at iteration {state.iteration}; "
                    "dropped (the others go on)"
                )
    ok = running & finite
    better = ok & (mse < state.best_mse)
    if better.any():
        before = np.asarray(u_before)
        state.best_u[better] = before[better]
        state.best_mse[better] = mse[better]
        state.improved_in_stage[better] = True
    stage_better = ok & (loss < state.stage_best)
    state.stage_best[stage_better] = loss[stage_better]
    state.stage_since = 0 if stage_better.any() else state.stage_since + 1
    h = state.history
    h["iteration"].append(state.iteration)
    h["stage"].append(state.stage_index)
    h["time"].append(np.where(running, state.clock, np.nan))
    h["loss"].append(np.where(running, loss, np.nan))
    h["mse"].append(np.where(running, mse, np.nan))
    h["noisy_mse"].append(np.where(running, noisy, np.nan))
    h["running"].append(running.copy())


def _end_stage(state, stall_limit, log):
    improved = state.improved_in_stage
    counting = stall_limit is not None
    state.stale_stages = np.where(improved | (not counting), 0, state.stale_stages + 1)
    stalled = (state.status == FitState.RUNNING) & (state.stale_stages >= (stall_limit or 1))
    if stalled.any():
        state.status[stalled] = FitState.STALLED
        if log:
            log(f"restarts {np.flatnonzero(stalled).tolist()} stalled; stopped")
    state.stage_index += 1
    state.stage_iter = 0
    state.stage_since = 0
    state.stage_best = np.full_like(state.stage_best, np.inf)
    state.improved_in_stage = np.zeros_like(improved)


def history_arrays(state: FitState) -> dict[str, np.ndarray]:
    """The history as arrays: per-iteration scalars and (iterations, restarts) tables."""
    out = {}
    for key in HISTORY_KEYS:
        values = state.history[key]
        out[key] = np.asarray(values) if values else np.zeros((0,))
    return out


def best_restart(state: FitState) -> int:
    mse = np.where(state.status == FitState.DROPPED, np.inf, state.best_mse)
    if not np.isfinite(mse).any():
        raise FitError("every restart produced a non-finite loss; nothing to report")
    return int(np.argmin(mse))


def clean_best(space: ParamSpace, base_space: ParamSpace, u: np.ndarray) -> np.ndarray:
    """The base program's parameters (no noise scales) from a normalised vector of `space`."""
    theta = np.asarray(u, np.float64) * space.scale
    by_component = dict(zip(zip(space.names, space.index, strict=True), theta, strict=True))
    theta = np.asarray(
        [by_component[c] for c in zip(base_space.names, base_space.index, strict=True)]
    )
    return np.clip(theta, base_space.lo, base_space.hi)  # float32 rounding at a bound


def psnr_of_mse(mse: float) -> float:
    """10 log10(1 / mse) in dB for images in [0, 1]: inf for 0, -inf for an infinite error
    (no restart measured yet), nan for nan."""
    if math.isnan(mse):
        return math.nan
    if mse <= 0:
        return math.inf
    return -math.inf if math.isinf(mse) else 10.0 * math.log10(1.0 / mse)
