"""Gradient-free baselines of sound matching (dissertation §4.4): NSGA-II (pymoo) on the
calibrated loss terms as objectives, CMA-ES (cma) on their calibrated sum, and the evaluator
both share.

Beside `audio.procedure` (the gradient fit) in the pipeline, used by `audio.compare`. A
baseline searches the fit's normalised vector u = θ / span (`optimize.space.ParamSpace`) over
every coordinate except the score spreads σ, which stay 0: each render is the deterministic
read-out synth (argmax μ per oscillator), so the categorical choice is encoded by four real
scores that NSGA-II's SBX/mutation and CMA-ES move like any other coordinate, and the
objective is noise-free, as direct search assumes. Points are clipped into the declared
ranges. Renders go through `procedure.Objective.evaluate` compiled once for a fixed batch (the
population; smaller batches are padded). Restarts run one after another, each under its share
of the time budget (seconds, compile excluded); the clock of a restart starts after its
clock starts before its first (initial) evaluation, as a fit's clock includes its first step.

What a restart records per evaluated batch: seconds since it began, the best calibrated loss
and the best multi-resolution spectral distance so far (`distance`: the L2 term summed over the
windows, the success measure of `audio.compare`).
"""

from __future__ import annotations

import importlib
import math
import time
from dataclasses import dataclass, field

import jax.numpy as jnp
import numpy as np

from dirax.audio.losses import TERMS, SpectralLoss
from dirax.audio.procedure import AudioFitConfig, Objective, SynthModel
from dirax.errors import AudioError

NSGA2_POPULATION = 20  # spec §6.1 item 17's smoke size; the chapter's 100 is a CLI option
SIGMA0 = 0.15  # CMA-ES initial step in normalised units (each coordinate spans ~1)
BAD_LOSS = 1e10  # what a non-finite render scores, so the optimisers move away from it


def distance_of(terms) -> np.ndarray:
    """The multi-resolution spectral distance of (..., 3, windows) term tables: the spectral
    L2 term (row 0) summed over the windows."""
    return np.sum(np.asarray(terms, np.float64)[..., TERMS.index("l2"), :], axis=-1)


class ReadoutEvaluator:
    """Batched loss terms of the read-out synth (every σ 0, seed 0) at points of the free
    coordinates (all but σ), compiled once for `batch` points."""

    def __init__(self, synth, loss: SpectralLoss, samples: int, batch: int):
        config = AudioFitConfig(
            samples=samples, rate=loss.rate, restarts=batch, method="ad", windows=loss.windows
        ).validate()
        self.objective = Objective(SynthModel(synth, samples, "ad"), loss, config)
        space = self.objective.space
        self.space, self.batch = space, int(batch)
        self.free = np.asarray([not name.endswith("_sigma") for name in space.names])
        # the search box: the declared range; an unbounded side (the scores mu) is the init
        # range widened by its own span
        init_lo, init_hi = space.init_bounds()
        lo = np.where(np.isfinite(space.lo), space.lo, init_lo - (init_hi - init_lo))
        hi = np.where(np.isfinite(space.hi), space.hi, init_hi + (init_hi - init_lo))
        self.lo, self.hi = (lo / space.scale)[self.free], (hi / space.scale)[self.free]
        if not (np.all(np.isfinite(self.lo)) and np.all(np.isfinite(self.hi))) or np.any(
            self.hi <= self.lo
        ):
            raise AudioError(
                f"{getattr(synth, 'name', synth)!r} has a parameter without a range; the "
                "gradient-free baselines search inside declared ranges (give each parameter "
                "lo= and hi=, or an init= range)"
            )
        self.weights = np.asarray(loss.weights, np.float64)
        self.seeds = jnp.zeros(self.batch, jnp.uint32)
        example = jnp.zeros((self.batch, space.size), jnp.float32)
        start = time.perf_counter()
        self._fn = self.objective.evaluate.lower(example, self.seeds).compile()
        self._fn(example, self.seeds)  # warm up outside any timed restart
        self.compile_seconds = time.perf_counter() - start
        self.renders = 0

    def free_of(self, u_full) -> np.ndarray:
        """The free coordinates of full normalised vectors (n, size) -> (n, free)."""
        return np.atleast_2d(np.asarray(u_full, np.float64))[:, self.free]

    def full_of(self, x) -> np.ndarray:
        """Free coordinates (n, free), clipped into the declared ranges -> full vectors with
        every σ 0."""
        x = np.clip(np.atleast_2d(np.asarray(x, np.float64)), self.lo, self.hi)
        full = np.zeros((len(x), self.space.size))
        full[:, self.free] = x
        return full

    def params_of(self, x) -> dict:
        """One point's parameters as params.json stores them (name -> float or list)."""
        return self.space.to_json(self.full_of(x)[0] * self.space.scale)

    def terms(self, x) -> np.ndarray:
        """(n, 3, windows) loss terms of the points `x` (n, free); non-finite entries stay."""
        full = self.full_of(x)
        out = []
        for start in range(0, len(full), self.batch):
            chunk = full[start : start + self.batch]
            padded = np.repeat(chunk[:1], self.batch, axis=0).astype(np.float32)
            padded[: len(chunk)] = chunk
            out.append(np.asarray(self._fn(jnp.asarray(padded), self.seeds))[: len(chunk)])
            self.renders += len(chunk)
        return np.concatenate(out).astype(np.float64)

    def objectives(self, terms) -> np.ndarray:
        """(n, 3) calibrated objectives λ_i Σ_w term_i,w (NSGA-II's), non-finite -> BAD_LOSS."""
        values = np.sum(terms, axis=-1) * self.weights
        return np.where(np.isfinite(values), values, BAD_LOSS)


class _OutOfBudget(Exception):
    """Raised inside an optimiser's loop once its restart's time is spent."""


@dataclass
class RestartTrace:
    """One restart's record: per evaluated batch the seconds since it began, the best
    calibrated loss (mean of the 3 objectives) and the best distance so far; its best point."""

    seconds: float
    start: float = field(default_factory=time.perf_counter)
    evaluations: int = 0
    times: list = field(default_factory=list)
    losses: list = field(default_factory=list)
    distances: list = field(default_factory=list)
    best_loss: float = math.inf
    best_distance: float = math.inf
    best_x: np.ndarray | None = None

    def elapsed(self) -> float:
        return time.perf_counter() - self.start

    def exhausted(self) -> bool:
        """The budget is spent (never before the first evaluation: a restart has a start)."""
        return bool(self.times) and self.elapsed() >= self.seconds

    def record(self, x, terms, objectives) -> None:
        """Count a batch, keep the best point (lowest calibrated loss) and log a row."""
        losses = objectives.mean(axis=1)
        distances = np.where(np.isfinite(distance_of(terms)), distance_of(terms), np.inf)
        k = int(np.argmin(losses))
        if losses[k] < self.best_loss:
            self.best_loss, self.best_x = float(losses[k]), np.array(x[k])
        self.best_distance = min(self.best_distance, float(np.min(distances)))
        self.evaluations += len(x)
        self.times.append(self.elapsed())
        self.losses.append(self.best_loss)
        self.distances.append(self.best_distance)


def _evaluate(evaluator: ReadoutEvaluator, trace: RestartTrace, x) -> np.ndarray:
    if trace.exhausted():
        raise _OutOfBudget
    terms = evaluator.terms(x)
    objectives = evaluator.objectives(terms)
    trace.record(np.atleast_2d(x), terms, objectives)
    return objectives


def nsga2_restart(
    evaluator: ReadoutEvaluator,
    population: np.ndarray,
    seconds: float,
    seed: int,
    generations: int | None = None,
):
    """NSGA-II (pymoo, ask and tell) from `population` (P, free) for `seconds` (and at most
    `generations` generations): the three calibrated terms are the objectives. Returns
    (trace, Pareto set X, its objectives F)."""
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.evaluator import Evaluator
    from pymoo.core.problem import Problem
    from pymoo.problems.static import StaticProblem

    problem = Problem(n_var=population.shape[1], n_obj=len(TERMS), xl=evaluator.lo, xu=evaluator.hi)
    algorithm = NSGA2(
        pop_size=len(population), sampling=np.clip(population, evaluator.lo, evaluator.hi)
    )
    algorithm.setup(
        problem, termination=("n_gen", generations or 10**9), seed=int(seed), verbose=False
    )
    trace = RestartTrace(seconds)
    try:
        while algorithm.has_next():
            offspring = algorithm.ask()
            objectives = _evaluate(evaluator, trace, offspring.get("X"))
            Evaluator().eval(StaticProblem(problem, F=objectives), offspring)
            algorithm.tell(infills=offspring)
    except _OutOfBudget:
        pass
    front = algorithm.opt if algorithm.opt is not None else algorithm.pop
    return trace, np.asarray(front.get("X")), np.asarray(front.get("F"))


def cmaes_restart(evaluator: ReadoutEvaluator, x0: np.ndarray, seconds: float, seed: int):
    """CMA-ES (cma, ask and tell) from `x0` for `seconds` on the calibrated loss (the mean of
    the three objectives), population `evaluator.batch`. Returns the trace."""
    import cma

    options = {
        "bounds": [list(evaluator.lo), list(evaluator.hi)],
        "popsize": evaluator.batch,
        "seed": int(seed),
        "tolfun": 1e-12,
        "tolx": 1e-10,
        "verbose": -9,
        "verb_log": 0,  # write no outcmaes/ files
        "verb_disp": 0,
    }
    trace = RestartTrace(seconds)
    x0 = np.clip(x0, evaluator.lo, evaluator.hi)
    try:
        _evaluate(evaluator, trace, x0[None, :])  # row 0: the start itself
        es = cma.CMAEvolutionStrategy(list(x0), SIGMA0, options)
        while not es.stop():
            population = np.asarray(es.ask())
            es.tell(list(population), _evaluate(evaluator, trace, population).mean(axis=1).tolist())
    except _OutOfBudget:
        pass
    return trace


@dataclass
class SearchResult:
    """Every restart of a gradient-free baseline: traces, and each one's best point."""

    method: str
    traces: list
    best_x: list  # per restart (free coordinates)
    pareto: list = field(default_factory=list)  # NSGA-II: per restart (X, F) of its front

    def tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(times, best distance so far) as (rows, restarts) tables (nan once a restart
        stopped) and each restart's total seconds."""
        rows = max(len(t.times) for t in self.traces)
        times = np.full((rows, len(self.traces)), np.nan)
        distances = np.full((rows, len(self.traces)), np.nan)
        for r, t in enumerate(self.traces):
            times[: len(t.times), r] = t.times
            distances[: len(t.distances), r] = np.where(
                np.isfinite(t.distances), t.distances, np.nan
            )
        total = np.asarray([t.times[-1] if t.times else 0.0 for t in self.traces])
        return times, distances, total


def run_search(
    method: str,
    evaluator: ReadoutEvaluator,
    starts: np.ndarray,
    seconds: float,
    seed: int,
    *,
    progress=None,
) -> SearchResult:
    """`method` ("nsga2" or "cmaes") once per row of `starts` (full normalised vectors), one
    restart after another, each for `seconds`. NSGA-II's population is the start and
    `evaluator.batch - 1` more uniform draws in the declared init ranges (the restarts'
    distribution). `progress(restart)` is called after each restart."""
    importlib.import_module("pymoo.algorithms.moo.nsga2" if method == "nsga2" else "cma")
    rng = np.random.default_rng([int(seed), 0x5C0])
    lo, hi = evaluator.space.init_bounds()
    traces, best, pareto = [], [], []
    for r, start in enumerate(evaluator.free_of(starts)):
        restart_seed = int(rng.integers(1, 2**31 - 1))
        if method == "nsga2":
            draws = lo + (hi - lo) * rng.uniform(size=(evaluator.batch - 1, len(lo)))
            population = np.vstack([start, evaluator.free_of(draws / evaluator.space.scale)])
            trace, front_x, front_f = nsga2_restart(evaluator, population, seconds, restart_seed)
            pareto.append((front_x, front_f))
        else:
            trace = cmaes_restart(evaluator, start, seconds, restart_seed)
        traces.append(trace)
        best.append(trace.best_x)
        if progress is not None:
            progress(r)
    return SearchResult(method, traces, best, pareto)


__all__ = [
    "NSGA2_POPULATION",
    "ReadoutEvaluator",
    "RestartTrace",
    "SearchResult",
    "cmaes_restart",
    "distance_of",
    "nsga2_restart",
    "run_search",
]
