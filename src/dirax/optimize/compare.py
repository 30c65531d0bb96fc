"""`dirax compare`: Aδ against its baselines on one shader and target (dissertation §3.4.1,
Table 3.2), under the same loss, the same restarts and a shared time budget.

The top of the evaluation pipeline, over `session.fit` (every gradient method) and
`baselines.run_baseline` (CMA-ES, Nelder-Mead, Powell). The reference "ours" (Aδ with random
variables) runs first, unbounded; it sets the success threshold of every method (2x its
minimum recorded error, §3.4.1) and the time budget: each other run may use `budget_factor`
x ours' loop time (compile excluded), as the whole batch of restarts for a fit, shared
equally among the restarts of a gradient-free baseline (they run one after another).

Variants (full mode; `quick=True` in brackets):
- ours: Aδ + random variables; O/wo: Aδ without; AD: plain autodiff, no random variables.
- FD*: central FD, {random variables, none} x h in {1e-1 .. 1e-5}: 10 [none x {1e-2, 1e-3}: 2].
- SPSA*: h in {1e-1 .. 1e-5} x {1 direction, half the parameters (noise scales counted)} x
  {random variables, none, vanilla = plain L2 and no noise}: 30 [1 direction, none,
  h in {1e-2, 1e-3}: 2]. An SPSA variant cheaper per iteration than ours gets more
  iterations (iters x ours' / its per-iteration time, probed once per group), so that it can
  run at least as long as ours (§3.4.1).
- FD* and SPSA* report the variant with the least error over all restarts. The variant sets
  are `baselines.variants`.
- CMA-ES, Nelder-Mead, Powell: one run each (see `baselines`), at most iters x (2n + 1)
  renders per restart (what an FD restart renders).
Every run draws `space.random_inits(restarts, default_rng(seed))` like `fit`; the spaces
with random variables hold extra noise scales, so ours' initial points are other draws than
those of the runs without (a property of `fit`).
"""

from __future__ import annotations

import contextlib
import io
import math
import re
import sys
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dirax.errors import DiraxError, FitError, RunInterrupted
from dirax.optimize import report, rundir
from dirax.optimize.baselines import BASELINES, BaselineResult, Variant, run_baseline, variants
from dirax.optimize.baselines import write_outputs as write_baseline_outputs
from dirax.optimize.fit import FitConfig, Objective, fit_model, initial_state, psnr_of_mse, run_loop
from dirax.optimize.session import FitInterrupted, FitResult, fit, target_array
from dirax.optimize.space import ParamSpace

LABELS = {
    "ours": "Ours",
    "o-wo": "O/wo",
    "fd": "FD*",
    "spsa": "SPSA*",
    "ad": "AD",
    **BASELINES,
}
METHODS = tuple(LABELS)
DEFAULT_BUDGET_FACTOR = 2.0
PROBE_ITERS = 6  # iterations timed to scale SPSA's iteration count
NEVER = "×"


@dataclass
class MethodRun:
    """A method's chosen variant: its result, (iterations, restarts) tables, and every
    variant tried (variant label, best error, successes, loop seconds)."""

    name: str
    variant: str
    result: FitResult | BaselineResult
    times: np.ndarray
    errors: np.ndarray
    total: np.ndarray  # seconds each restart ran
    tried: list = field(default_factory=list)

    @property
    def label(self) -> str:
        return LABELS[self.name]

    @property
    def best_error(self) -> float:
        return float(np.nanmin(self.errors)) if np.isfinite(self.errors).any() else math.inf

    @property
    def iterations_per_second(self) -> float:
        seconds = float(np.sum(self.total))
        return float(np.isfinite(self.errors).sum()) / seconds if seconds > 0 else math.nan

    def summary(self) -> dict:
        return {
            "method": self.name,
            "label": self.label,
            "variant": self.variant,
            # a method whose every restart failed has no finite error: JSON null, not NaN/inf
            "best_mse": finite_or_none(self.best_error),
            "psnr_db": finite_or_none(psnr_of_mse(self.best_error)),
            "best_mse_clean_render": getattr(self.result, "mse_1spp", self.result.mse),
            "iterations_per_second": self.iterations_per_second,
            "restart_seconds": [float(t) for t in self.total],
            "success": self.result.success,
            "variants": self.tried,
        }


def finite_or_none(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


@dataclass
class CompareResult:
    """Every method's chosen run, the shared threshold and budget, and the files written."""

    program: str
    size: tuple[int, int]
    settings: dict
    threshold: float
    budget_seconds: float
    runs: dict  # method name -> MethodRun, in METHODS order
    files: dict = field(default_factory=dict)

    def summary(self) -> dict:
        return json_safe(
            {
                "program": self.program,
                "size": list(self.size),
                "settings": self.settings,
                "threshold": self.threshold,
                "budget_seconds": self.budget_seconds,
                "methods": {name: run.summary() for name, run in self.runs.items()},
            }
        )


def parse_methods(methods) -> tuple[str, ...]:
    """None (all), "a,b" or names -> canonical names in METHODS order; ours always included
    (it sets the threshold and the budget). Case, '-', '_' and '/' are ignored: cmaes,
    CMA_ES and cma-es all name CMA-ES."""
    return parse_method_names(methods, METHODS, always=("ours",))


def parse_method_names(methods, valid, always=(), error=DiraxError) -> tuple[str, ...]:
    """`parse_methods` over any list of `valid` names (`always` joins every choice); an
    unknown name raises `error` listing the valid ones."""
    if methods is None:
        return tuple(valid)
    names = methods.split(",") if isinstance(methods, str) else list(methods)
    keys = {re.sub(r"[^a-z0-9]", "", m): m for m in valid}
    chosen, unknown = set(always), []
    for name in names:
        key = re.sub(r"[^a-z0-9]", "", str(name).lower())
        if key in keys:
            chosen.add(keys[key])
        elif key:
            unknown.append(str(name).strip())
    if unknown:
        raise error(
            f"unknown method(s) {', '.join(repr(u) for u in unknown)}; valid methods are "
            f"{', '.join(valid)}"
        )
    return tuple(m for m in valid if m in chosen)


def _half_parameters(program, size, random_variables: bool) -> int:
    config = FitConfig(size=size, random_variables=random_variables)
    return max(1, math.ceil(ParamSpace.of(fit_model(program, config)[1]).size / 2))


def _seconds_per_iteration(program, target, options, restarts, seed) -> float:
    """Median batched-step time of a fit configuration over PROBE_ITERS iterations."""
    size = (target.shape[1], target.shape[0])
    config = FitConfig(size=size, iters=PROBE_ITERS, restarts=restarts, seed=seed, **options)
    model = fit_model(program, config.validate())[1]
    objective = Objective(model, target, config)
    rng = np.random.default_rng(seed)
    state = initial_state(objective, objective.space.random_inits(restarts, rng))
    run_loop(objective, state)
    clock = np.asarray(state.history["time"])[:, 0]  # restart 0's share of each batch
    return float(np.median(np.diff(np.concatenate([[0.0], clock])))) * restarts


def _tables(result):
    """(times, errors, per-restart seconds) of a FitResult or a BaselineResult."""
    times = np.asarray(result.times, np.float64)
    total = getattr(result, "total", None)
    if total is None:
        total = result.restart_seconds
    return times, np.asarray(result.errors, np.float64), np.asarray(total, np.float64)


class CompareInterrupted(RunInterrupted, FitError):
    """Ctrl-C during a compare; the methods finished so far were written out."""


def compare(
    program,
    target,
    *,
    size=None,
    restarts: int = 16,
    iters: int = 2000,
    seed: int = 0,
    out=None,
    methods=None,
    budget_factor: float = DEFAULT_BUDGET_FACTOR,
    quick: bool = False,
    progress: bool = True,
) -> CompareResult:
    """Run ours and the chosen baselines (`methods`: None for all of METHODS, or names) on
    `program` against `target` (a path or an (H, W, 3) array); `size` (width, height) as in
    `fit`. Writes table.md, convergence.png, compare.json and a folder per method (its chosen
    variant's outputs) into `out` when given. Progress lines go to stderr."""
    names = parse_methods(methods)
    _check(program, restarts, iters, budget_factor)
    target = target_array(target, size)
    size = (target.shape[1], target.shape[0])
    half_rv, half_plain = (_half_parameters(program, size, rv) for rv in (True, False))
    plan = [v for name in names for v in variants(name, quick, half_rv, half_plain)]
    settings: dict[str, object] = {"restarts": restarts, "iters": iters, "seed": seed}
    settings["quick"] = quick
    settings |= {"budget_factor": float(budget_factor), "methods": list(names)}
    settings["variants"] = {n: sum(v.method == n for v in plan) for n in names}
    runner = _Runner(program, target, size, restarts, iters, seed, budget_factor, progress)
    result = None
    try:
        for k, variant in enumerate(plan, start=1):  # ours first: METHODS starts with it
            head = f"[{k}/{len(plan)}] {LABELS[variant.method]} {variant.label}".rstrip()
            outcome = runner.run(variant, head)
            if result is None:
                result = CompareResult(
                    program.name, size, settings, runner.threshold, runner.budget, {}
                )
            run = _keep(result.runs, variant, outcome)
            runner.say(
                f"{head}: best MSE {run.best_error:.4g}, {outcome.success['succeeded']}/"
                f"{restarts} succeeded, {float(run.total.sum()):.2f} s"
            )
    except (KeyboardInterrupt, FitInterrupted):
        if result is not None and out is not None:
            write_outputs(out, result)
        where = f"; the methods finished so far are in {out}" if result and out else ""
        raise CompareInterrupted(f"compare interrupted{where}") from None
    assert result is not None, "ours always runs, so the plan is never empty"
    if out is not None:
        result.files = write_outputs(out, result)
    return result


def _check(program, restarts, iters, budget_factor) -> None:
    for name, value in (("restarts", restarts), ("iters", iters)):
        if not isinstance(value, (int, np.integer)) or value < 1:
            raise FitError(f"{name} must be a positive integer, got {value!r}")
    number = isinstance(budget_factor, (int, float, np.floating))
    if not number or not math.isfinite(budget_factor) or budget_factor <= 0:
        raise FitError(
            f"the budget factor must be a finite number > 0 (a multiple of ours' loop time), "
            f"got {budget_factor!r}"
        )
    if not program.params:
        raise FitError(f"program {program.name!r} has no parameters to fit")


def _keep(runs: dict, variant: Variant, outcome) -> MethodRun:
    """Record `outcome` under its method, keeping the variant with the least error (FD*,
    SPSA*: "the minimum error across all restarts", §3.4.1)."""
    times, errors, total = _tables(outcome)
    candidate = MethodRun(variant.method, variant.label, outcome, times, errors, total)
    entry = {"variant": variant.label, "best_mse": finite_or_none(candidate.best_error)}
    entry |= {"succeeded": outcome.success["succeeded"], "seconds": float(total.sum())}
    if variant.options.get("method") == "spsa":
        entry["iters"] = outcome.config.iters
    previous = runs.get(variant.method)
    tried = (previous.tried if previous else []) + [entry]
    if previous is None or candidate.best_error < previous.best_error:
        runs[variant.method] = candidate
    runs[variant.method].tried = tried
    return candidate


class _Runner:
    """Runs variants in plan order: ours first (it fixes `threshold` and `budget`), then
    each baseline under them. Prints a line before and after every run."""

    def __init__(self, program, target, size, restarts, iters, seed, budget_factor, progress):
        self.program, self.target, self.iters = program, target, iters
        self.common = {"size": size, "restarts": restarts, "seed": seed}
        self.budget_factor, self.progress = budget_factor, progress
        self.threshold = self.budget = self.ours_iter = None
        self.probes: dict = {}  # SPSA (samples, rv, multiscale) -> seconds per iteration

    def say(self, message: str) -> None:
        if self.progress:
            print(f"dirax compare: {message}", file=sys.stderr, flush=True)

    def run(self, variant: Variant, head: str):
        if self.threshold is None:
            self.say(f"{head}: running (the reference: sets the threshold and time budget)")
            outcome = self._fit(iters=self.iters, **variant.options)
            self.threshold = float(outcome.success["threshold"])
            self.ours_iter = outcome.wall_seconds / max(1, len(outcome.history["iteration"]))
            self.budget = max(1e-3, self.budget_factor * outcome.wall_seconds)
        else:
            self.say(f"{head}: running (budget {self.budget:.3g} s)")
            outcome = (
                self._baseline(variant) if variant.method in BASELINES else self._other(variant)
            )
        return outcome

    def _fit(self, **kwargs):
        """`fit` without its own progress bar; its log lines go to `say`, not stdout."""
        buffer = io.StringIO()
        with contextlib.redirect_stdout(buffer), warnings.catch_warnings():
            # fit's progress line takes nanmedians of restarts that all stopped
            warnings.filterwarnings("ignore", "All-NaN slice", RuntimeWarning)
            outcome = fit(
                self.program, self.target, prune=False, progress=False, **self.common, **kwargs
            )
        for line in buffer.getvalue().splitlines():
            if line.strip():
                self.say(f"  {line.removeprefix('dirax fit: ')}")
        return outcome

    def _baseline(self, variant: Variant):
        config = FitConfig(self.common["size"], random_variables=False)
        n = ParamSpace.of(fit_model(self.program, config)[1]).size
        return run_baseline(
            variant.method,
            self.program,
            self.target,
            threshold=self.threshold,
            time_budget=self.budget / self.common["restarts"],  # restarts run one by one
            max_evals=self.iters * (2 * n + 1),
            restarts=self.common["restarts"],
            seed=self.common["seed"],
        )

    def _other(self, variant: Variant):
        options = dict(variant.options)
        iters = self.iters
        if options.get("method") == "spsa":
            group = (options["spsa_samples"], options["random_variables"], options["multiscale"])
            if group not in self.probes:  # the step size does not change the cost
                self.say(f"  timing {PROBE_ITERS} SPSA iterations to scale its iteration count")
                probe = {k: v for k, v in options.items() if k != "fd_step"}
                self.probes[group] = _seconds_per_iteration(
                    self.program, self.target, probe, self.common["restarts"], self.common["seed"]
                )
            per_iter = self.probes[group]
            if per_iter > 0:  # cheaper than ours: more iterations, to run at least as long
                iters = max(iters, math.ceil(iters * self.ours_iter / per_iter))
        return self._fit(iters=iters, threshold=self.threshold, time_limit=self.budget, **options)


def _seconds(value) -> str:
    return NEVER if value is None or not math.isfinite(value) else f"{value:.3g}"


def markdown_table(result: CompareResult) -> str:
    """A Table 3.2-style markdown table of every method, with a short legend."""
    s = result.settings
    lines = [
        f"# dirax compare: {result.program} at {result.size[0]}x{result.size[1]}",
        "",
        f"{s['restarts']} restarts x {s['iters']} iterations, seed {s['seed']}"
        f"{' (quick variant set)' if s['quick'] else ''}. Success: an error below "
        f"{result.threshold:.4g} (2 x ours' minimum). Time budget of each baseline: "
        f"{s['budget_factor']:g} x ours' loop time = {result.budget_seconds:.3g} s.",
        "",
        "| Method | Variant | Succeeded | Median success (s) | Exp. time to success (s) "
        "| Best MSE | PSNR (dB) | it/s |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for run in result.runs.values():
        success = run.result.success
        variant = run.variant or "-"
        if len(run.tried) > 1:
            variant += f" (best of {len(run.tried)})"
        psnr = psnr_of_mse(run.best_error)
        lines.append(
            f"| {run.label} | {variant} | {success['succeeded']}/{success['restarts']} | "
            f"{_seconds(success['median_success_time_s'])} | "
            f"{_seconds(success['expected_time_to_success_s'])} | {run.best_error:.4g} | "
            f"{'inf' if math.isinf(psnr) else f'{psnr:.2f}'} | {run.iterations_per_second:.4g} |"
        )
    legend = (
        f"Seconds of compute per restart, compile excluded; {NEVER}: never succeeded. Best "
        "MSE: the least recorded full-resolution MSE of all restarts (noisy where random "
        "variables are on). it/s per restart: Adam steps of a fit, generations of CMA-ES, "
        "evaluations of Nelder-Mead and Powell."
    )
    return "\n".join([*lines, "", legend, ""])


def write_outputs(out_dir, result: CompareResult) -> dict[str, Path]:
    """table.md, convergence.png, compare.json and one folder per method into `out_dir`."""
    out = Path(out_dir)
    rundir.before_write(out)  # a --force claim on `out`: the earlier run goes now
    out.mkdir(parents=True, exist_ok=True)
    files = {name: out / name for name in ("table.md", "convergence.png", "compare.json")}
    for name, run in result.runs.items():
        folder = out / name
        if run.name in BASELINES:
            write_baseline_outputs(folder, run.result)
        else:
            report.write_outputs(folder, run.result)
        files[name] = folder
    rundir.write_text(files["table.md"], markdown_table(result))  # atomic, as report's files
    runs = {
        f"{run.label} {run.variant}".strip() if run.name in ("fd", "spsa") else run.label: (
            run.times,
            run.errors,
            run.result.success["median_success_time_s"],
        )
        for run in result.runs.values()
    }
    title = f"{result.program}: {result.settings['restarts']} restarts"
    report.plot_convergence(files["convergence.png"], runs, result.threshold, title)
    summary = result.summary()
    summary["files"] = {k: str(v) for k, v in files.items()}
    report.write_json(files["compare.json"], summary)
    return files


def json_safe(value):
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value
