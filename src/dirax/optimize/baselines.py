"""The baselines of shader fitting (dissertation §3.4.1, Table 3.2): the variant sets of the
gradient methods (FD*, SPSA*, ...; run by `session.fit`), and the gradient-free baselines
CMA-ES, Nelder-Mead and Powell on the same loss and restarts as a fit.

Beside `optimize.fit` in the pipeline, and used by `optimize.compare`. A baseline sees the
program exactly as `fit(..., random_variables=False)` does (`fit_model`: resampled to the
render size, no random variables, so every render is noise-free and the objective is
deterministic, which direct-search methods assume), in the same normalised vector u = theta /
range (`ParamSpace`), from the same random initialisations
(`space.random_inits(restarts, default_rng(seed))`). The objective is the FULL SUM of all the
multi-scale loss terms (the last stage of the fit's schedule: all blurred and pyramid terms,
which keep coarse cues that a plain full-resolution L2 lacks); the recorded error is the plain
full-resolution MSE, like a fit's, as the best so far. Restarts run one after another, each
under a time budget (seconds, compile excluded) and an evaluation budget (renders).

Renders go through `Objective.evaluate` compiled ONCE per run for a fixed batch size
(`BatchEvaluator`): CMA-ES evaluates each population as one batch (padded to the compiled
size), Nelder-Mead and Powell one point at a time through a batch of one. Points are clipped
into the declared ranges [lo / range, hi / range] before every render.
"""

from __future__ import annotations

import importlib
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from dirax.errors import FitError, check_seed
from dirax.optimize import report
from dirax.optimize.fit import FitConfig, Objective, fit_model, psnr_of_mse
from dirax.optimize.images import save_png
from dirax.optimize.space import ParamSpace
from dirax.optimize.success import SUCCESS_FACTOR, summarize

BASELINES = {"cma-es": "CMA-ES", "nelder-mead": "Nelder-Mead", "powell": "Powell"}
STEPS = (1e-1, 1e-2, 1e-3, 1e-4, 1e-5)  # FD/SPSA steps, normalised units (§3.4.1)
QUICK_STEPS = (1e-2, 1e-3)
SIGMA0 = 0.1  # CMA-ES initial step: a tenth of every parameter's range (u is normalised)
SIMPLEX_STEP = 0.05  # Nelder-Mead initial simplex edge, normalised units
BAD_LOSS = 1e10  # what a non-finite render scores, so the optimisers move away from it


@dataclass(frozen=True)
class Variant:
    """One configuration of a method of Table 3.2: `options` go to `fit` (none for the
    gradient-free baselines)."""

    method: str
    label: str
    options: dict = field(default_factory=dict)


def _step(h: float) -> str:
    e = math.log10(h)
    return f"h=1e{round(e)}" if abs(e - round(e)) < 1e-9 else f"h={h:g}"


def variants(name: str, quick: bool, half_rv: int, half_plain: int) -> list[Variant]:
    """The variants of method `name` (`compare.METHODS`) in full or `quick` mode: FD* sweeps
    {rv, no rv} x STEPS (quick: no rv x QUICK_STEPS); SPSA* sweeps STEPS x {1 direction,
    half the parameters} x {rv, no rv, vanilla} (quick: 1 direction, no rv, QUICK_STEPS).
    `half_rv`/`half_plain`: half the optimised parameters with / without random variables
    (the noise scales count, §3.4.1)."""
    if name == "ours":
        return [Variant(name, "Aδ + random variables", {"random_variables": True})]
    if name == "o-wo":
        return [Variant(name, "Aδ, no random variables", {"random_variables": False})]
    if name == "ad":
        return [Variant(name, "no random variables", {"method": "ad", "random_variables": False})]
    steps = QUICK_STEPS if quick else STEPS
    out = []
    if name == "fd":
        for rv in (False,) if quick else (True, False):
            options = {"method": "fd", "random_variables": rv}
            for h in steps:
                label = f"{_step(h)}, {'rv' if rv else 'no rv'}"
                out.append(Variant(name, label, options | {"fd_step": h}))
    if name == "spsa":
        modes = [("rv", True, True), ("no rv", False, True), ("vanilla", False, False)]
        for mode, rv, multiscale in modes[1:2] if quick else modes:
            for samples in (1,) if quick else (1, half_rv if rv else half_plain):
                options = {"method": "spsa", "spsa_samples": samples, "random_variables": rv}
                options["multiscale"] = multiscale  # vanilla: plain full-resolution L2
                for h in steps:
                    label = f"{_step(h)}, {samples} dir., {mode}"
                    out.append(Variant(name, label, options | {"fd_step": h}))
    return out or [Variant(name, "")]


class _OutOfBudget(Exception):
    """Raised from inside an optimiser's objective once the restart's budget is spent."""


class BatchEvaluator:
    """`objective.evaluate` compiled once for `batch` points: (staged loss, full-res MSE).

    Smaller requests are padded with copies of their first point, larger ones split into
    batches, so no call ever traces or compiles again (`compiles` stays 1)."""

    def __init__(self, objective: Objective, batch: int):
        space = objective.space
        self.batch, self.size = int(batch), space.size
        self.lo = space.lo / space.scale
        self.hi = space.hi / space.scale
        # all terms summed: the objective of the baselines (see the module docstring)
        self.weights = jnp.ones(objective.loss.n_terms, jnp.float32)
        self.seeds = jnp.zeros(self.batch, jnp.uint32)  # no random variables: seeds unused
        example = jnp.zeros((self.batch, self.size), jnp.float32)
        start = time.perf_counter()
        self._fn = objective.evaluate.lower(example, self.weights, self.seeds).compile()
        self._fn(example, self.weights, self.seeds)  # warm up outside any timed restart
        self.compile_seconds = time.perf_counter() - start
        self.compiles, self.calls = 1, 0

    def clip(self, u) -> np.ndarray:
        return np.clip(np.asarray(u, np.float64), self.lo, self.hi)

    def __call__(self, points) -> tuple[np.ndarray, np.ndarray]:
        points = self.clip(np.atleast_2d(points))
        losses, mses = [], []
        for start in range(0, len(points), self.batch):
            chunk = points[start : start + self.batch]
            padded = np.repeat(chunk[:1], self.batch, axis=0).astype(np.float32)
            padded[: len(chunk)] = chunk
            loss, mse = self._fn(jnp.asarray(padded), self.weights, self.seeds)
            self.calls += 1
            losses.append(np.asarray(loss, np.float64)[: len(chunk)])
            mses.append(np.asarray(mse, np.float64)[: len(chunk)])
        loss, mse = np.concatenate(losses), np.concatenate(mses)
        return np.where(np.isfinite(loss), loss, BAD_LOSS), np.where(np.isfinite(mse), mse, np.nan)


class _Restart:
    """One restart's budget and trajectory: every call evaluates points, records one row
    (seconds since the restart began, best full-resolution MSE so far) and returns losses."""

    def __init__(self, evaluator: BatchEvaluator, seconds: float, max_evals: int):
        self.evaluator, self.seconds, self.max_evals = evaluator, seconds, max_evals
        self.start = time.perf_counter()
        self.evals = 0
        self.rows_t: list[float] = []
        self.rows_e: list[float] = []
        self.best_mse, self.best_u = math.inf, None

    def elapsed(self) -> float:
        return time.perf_counter() - self.start

    def exhausted(self, upcoming: int = 1) -> bool:
        return self.evals + upcoming > self.max_evals or self.elapsed() >= self.seconds

    def __call__(self, points, check: bool = True) -> np.ndarray:
        if check and self.exhausted(len(np.atleast_2d(points))):
            raise _OutOfBudget
        points = self.evaluator.clip(np.atleast_2d(points))
        loss, mse = self.evaluator(points)
        self.evals += len(points)
        if np.isfinite(mse).any():
            k = int(np.nanargmin(mse))
            if mse[k] < self.best_mse:
                self.best_mse, self.best_u = float(mse[k]), points[k].copy()
        self.rows_t.append(self.elapsed())
        self.rows_e.append(self.best_mse if math.isfinite(self.best_mse) else np.nan)
        return loss


def _cma_es(trace: _Restart, u0, lo, hi, seed: int, popsize: int) -> None:
    import cma  # imported (slowly, once) by run_baseline before any restart's clock starts

    bounds = [[v if math.isfinite(v) else None for v in side] for side in (lo, hi)]
    options = {
        "bounds": bounds,
        "popsize": popsize,
        "seed": seed,
        "maxfevals": trace.max_evals,
        "tolfun": 1e-12,
        "tolx": 1e-9,
        "verbose": -9,
        "verb_log": 0,  # write no outcmaes/ files
        "verb_disp": 0,
    }
    es = cma.CMAEvolutionStrategy(list(u0), SIGMA0, options)
    while not es.stop() and not trace.exhausted(popsize):
        population = es.ask()
        losses = trace(np.asarray(population))  # the whole population: one batched render
        es.tell(population, losses.tolist())


def _scipy(trace: _Restart, u0, lo, hi, method: str) -> None:
    from scipy.optimize import minimize

    bounds = [
        (a if math.isfinite(a) else None, b if math.isfinite(b) else None)
        for a, b in zip(lo, hi, strict=True)
    ]
    if method == "Nelder-Mead":
        # explicit simplex: scipy's default (5% of each coordinate) collapses near u = 0
        steps = np.where(u0 + SIMPLEX_STEP <= hi, SIMPLEX_STEP, -SIMPLEX_STEP)
        simplex = np.vstack([u0, u0 + np.diag(steps)])
        options = {"initial_simplex": simplex, "xatol": 1e-8, "fatol": 1e-12, "adaptive": True}
    else:
        options = {"xtol": 1e-6, "ftol": 1e-12}
    options["maxfev"] = trace.max_evals
    minimize(lambda u: float(trace(u)[0]), u0, method=method, bounds=bounds, options=options)


@dataclass
class BaselineResult:
    """What a gradient-free baseline found. `times`/`errors` are (rows, restarts) tables in
    FitResult's format (nan once a restart stopped): a row per CMA-ES generation or per
    Nelder-Mead/Powell evaluation, the seconds since the restart began and the best
    full-resolution MSE so far. `total` is each restart's runtime."""

    method: str
    label: str
    times: np.ndarray
    errors: np.ndarray
    total: np.ndarray
    evaluations: np.ndarray
    best_restart: int
    best_u: np.ndarray
    params: dict
    mse: float
    restart_mse: list[float]
    image: np.ndarray
    initial: np.ndarray
    target: np.ndarray
    settings: dict
    batch_size: int
    compiles: int
    success: dict = field(default_factory=dict)

    @property
    def psnr(self) -> float:
        return psnr_of_mse(self.mse)

    def summary(self) -> dict:
        return {
            "method": self.method,
            "best_mse": self.mse,
            "psnr_db": self.psnr if math.isfinite(self.psnr) else None,
            "best_restart": self.best_restart,
            "restart_best_mse": [m if math.isfinite(m) else None for m in self.restart_mse],
            "restart_seconds": [float(t) for t in self.total],
            "restart_evaluations": [int(n) for n in self.evaluations],
            "success": self.success,
            "settings": self.settings,
        }


@dataclass(frozen=True)
class BaselineOptions:
    """What `run_baseline` is asked beside the method, the program and the target (its
    keywords, same defaults)."""

    size: tuple[int, int] | None = None
    restarts: int = 16
    seed: int = 0
    time_budget: float = 10.0
    max_evals: int = 100_000
    popsize: int | None = None
    threshold: float | None = None
    log: Callable[[str], object] | None = None  # called with a line after each restart


def run_baseline(
    method: str,
    program,
    target,
    *,
    size=None,
    restarts: int = 16,
    seed: int = 0,
    time_budget: float = 10.0,
    max_evals: int = 100_000,
    popsize: int | None = None,
    threshold: float | None = None,
    log=None,
) -> BaselineResult:
    """Run baseline `method` (one of BASELINES) on `program` against `target` (a path or an
    (H, W, 3) array), `restarts` restarts one after another, each for at most `time_budget`
    seconds and `max_evals` renders. `popsize` is CMA-ES's population (default 4 + 3 ln n).
    `threshold`: the success threshold (default 2x the best error found); `log(message)` is
    called after each restart."""
    options = BaselineOptions(
        size=size,
        restarts=restarts,
        seed=seed,
        time_budget=time_budget,
        max_evals=max_evals,
        popsize=popsize,
        threshold=threshold,
        log=log,
    )
    return run_baseline_with(method, program, target, options)


def run_baseline_with(method: str, program, target, options: BaselineOptions) -> BaselineResult:
    """`run_baseline` with its keywords gathered in `options`."""
    from dirax.optimize.session import target_array

    _check_request(method, options)
    target = target_array(target, options.size)
    size = (target.shape[1], target.shape[0])
    config = FitConfig(
        size=size, restarts=1, seed=options.seed, method="ad", random_variables=False
    )
    view, model = fit_model(program, config.validate())
    objective = Objective(model, target, config)
    space = objective.space
    lam = _population(space.size, options.popsize)
    evaluator = BatchEvaluator(objective, lam if method == "cma-es" else 1)
    importlib.import_module("cma" if method == "cma-es" else "scipy.optimize")  # off the clock
    # the same draws as fit(..., random_variables=False): one generator, all restarts at once
    rng = np.random.default_rng(options.seed)
    inits = evaluator.clip(space.to_u(space.random_inits(options.restarts, rng)))
    traces = _run_restarts(method, evaluator, inits, lam, options)
    settings = {
        "size": list(size),
        "restarts": options.restarts,
        "seed": options.seed,
        "time_budget_s": float(options.time_budget),
        "max_evals": int(options.max_evals),
        "objective": "sum of all multi-scale loss terms, noise-free renders",
        **({"popsize": lam, "sigma0": SIGMA0} if method == "cma-es" else {}),
    }
    threshold = options.threshold
    return _result(method, view, space, target, traces, evaluator, inits, threshold, settings)


def _check_request(method: str, options: BaselineOptions) -> None:
    if method not in BASELINES:
        raise FitError(
            f"unknown baseline {method!r}; the gradient-free baselines are {', '.join(BASELINES)}"
        )
    restarts, time_budget, max_evals = options.restarts, options.time_budget, options.max_evals
    if not isinstance(restarts, (int, np.integer)) or restarts < 1:
        raise FitError(f"restarts must be at least 1, got {restarts!r}")
    if not (isinstance(time_budget, (int, float, np.floating)) and time_budget > 0):
        raise FitError(f"time_budget must be > 0 seconds, got {time_budget!r}")
    if not isinstance(max_evals, (int, np.integer)) or max_evals < 1:
        raise FitError(f"max_evals must be a positive integer, got {max_evals!r}")
    check_seed(options.seed)


def _population(n: int, popsize: int | None) -> int:
    """CMA-ES's population: `popsize`, or 4 + floor(3 ln n) for n parameters."""
    lam = int(popsize or 4 + math.floor(3 * math.log(n)))
    if lam < 2:
        raise FitError(f"the CMA-ES population must be at least 2, got {lam}")
    return lam


def _run_restarts(method, evaluator, inits, lam: int, options: BaselineOptions) -> list:
    """The restarts one after another, each from its row of `inits` under its budget."""
    restarts = options.restarts
    seeds = np.random.default_rng([options.seed, 0xC3A]).integers(1, 2**31 - 1, size=restarts)
    traces = []
    for r in range(restarts):
        trace = _Restart(evaluator, float(options.time_budget), int(options.max_evals))
        try:
            trace(inits[r], check=False)  # row 0, whatever the budget: the initialisation
            if method == "cma-es":
                _cma_es(trace, inits[r], evaluator.lo, evaluator.hi, int(seeds[r]), lam)
            else:
                _scipy(trace, inits[r], evaluator.lo, evaluator.hi, BASELINES[method])
        except _OutOfBudget:
            pass
        traces.append(trace)
        if options.log:
            options.log(
                f"{BASELINES[method]} restart {r + 1}/{restarts}: best MSE {trace.best_mse:.4g} "
                f"after {trace.evals} renders, {trace.elapsed():.2f} s"
            )
    return traces


def _result(method, view, space, target, traces, evaluator, inits, threshold, settings):
    rows = max(len(t.rows_t) for t in traces)
    times = np.full((rows, len(traces)), np.nan)
    errors = np.full((rows, len(traces)), np.nan)
    for r, t in enumerate(traces):
        times[: len(t.rows_t), r] = t.rows_t
        errors[: len(t.rows_e), r] = t.rows_e
    total = np.asarray([t.rows_t[-1] if t.rows_t else 0.0 for t in traces])
    restart_mse = [t.best_mse for t in traces]
    if not any(math.isfinite(m) for m in restart_mse):
        raise FitError(f"every {BASELINES[method]} restart rendered non-finite images")
    best = int(np.argmin(restart_mse))
    best_u = traces[best].best_u
    base = ParamSpace.of(view)  # == space: no random variables were added
    params = base.to_json(best_u * space.scale)
    width, height = settings["size"]
    image = np.asarray(view.render(width, height, params))
    initial = np.asarray(view.render(width, height, base.to_json(inits[best] * space.scale)))
    floor = float(np.nanmin(errors))
    chosen = threshold if threshold is not None else SUCCESS_FACTOR * floor
    return BaselineResult(
        method=method,
        label=BASELINES[method],
        times=times,
        errors=errors,
        total=total,
        evaluations=np.asarray([t.evals for t in traces]),
        best_restart=best,
        best_u=best_u,
        params=params,
        mse=float(np.mean((image - target) ** 2)),
        restart_mse=restart_mse,
        image=image,
        initial=initial,
        target=target,
        settings=settings,
        batch_size=evaluator.batch,
        compiles=evaluator.compiles,
        success=summarize(times, errors, total, chosen),
    )


def write_outputs(out_dir, result: BaselineResult) -> dict[str, Path]:
    """params.json, result.png, compare.png, convergence.png and summary.json of a baseline
    (the fit's files less history.csv) into `out_dir`; returns name -> path."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    names = ("params.json", "result.png", "compare.png", "convergence.png", "summary.json")
    paths = {name: out / name for name in names}
    report.write_json(paths["params.json"], report.params_document(result.params))
    save_png(paths["result.png"], result.image)
    save_png(
        paths["compare.png"], report.compare_image(result.target, result.initial, result.image)
    )
    runs = {result.label: (result.times, result.errors, result.success["median_success_time_s"])}
    report.plot_convergence(
        paths["convergence.png"],
        runs,
        result.success["threshold"],
        f"{result.label}: {len(result.total)} restarts",
    )
    report.write_json(paths["summary.json"], result.summary())
    return paths
