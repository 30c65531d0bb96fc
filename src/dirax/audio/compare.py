"""`dx.audio.compare` (`dirax synth-compare`): Aδ beside its baselines on one synth and target,
at equal wall time (dissertation §4.4; issue 15, scope 7).

The top of the audio evaluation pipeline, over `audio.matching.fit` (the gradient methods)
and `audio.baselines` (the gradient-free ones). Methods, in the order they run:

- adelta: `dx.audio.fit` as it is (Aδ). The reference: its loop time (compile excluded) times
  `budget_factor` is every other method's budget, and its calibration λ weigh everyone's loss.
- ad: the same pipeline, seeds and starts, gradients by plain AD, for the same wall time (an
  iteration cheaper than ours' runs more of them, up to ITERS_HEADROOM x iters).
- tanh: what a user of today's JAX synths does: the synth with `smooth_waveforms=K` (tanh
  square and saw, softmax mix of waveforms: SynthAX, DiffMoog) and `jax.grad` (plain AD),
  same pipeline, starts and budget; its results are read out (argmax mu) and judged on the
  sharp synth, which made the target. The FM synth only.
- nsga2: pymoo NSGA-II on the three calibrated terms; cmaes: cma on their mean. Each restart
  gets budget / restarts seconds (they run one after another), from the same starts.

Every result is judged the same way: a restart's read-out parameters (every sigma 0) render the
sharp synth, and its DISTANCE is the multi-resolution spectral distance (the L2 term summed
over the windows) relative to the target's distance from silence (1 = as far as silence). A
restart succeeds when its distance is below `threshold` (default SUCCESS_FACTOR x the least
distance over every method's restarts, the §3.4.1 convention); its time to success is the first
logged time its recorded distance fell below the threshold (its total time if only the read-out
did). The convergence plot shows each restart's best recorded distance against its clock (the
gradient methods log their training renders: Aδ and AD the stochastic scores, tanh the smoothed
synth; the gradient-free ones the read-out).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dirax.audio.baselines import NSGA2_POPULATION, ReadoutEvaluator, distance_of, run_search
from dirax.audio.losses import MAG_EPS, WINDOWS, SpectralLoss
from dirax.audio.matching import AudioFitInterrupted, fit, target_of
from dirax.audio.pitch import estimate_f0, pitch_verdict
from dirax.audio.procedure import SynthModel
from dirax.audio.wav import DEFAULT_RATE, Target
from dirax.errors import AudioError, RunInterrupted
from dirax.optimize import report, rundir
from dirax.optimize.compare import finite_or_none, json_safe, parse_method_names
from dirax.optimize.success import SUCCESS_FACTOR, expected_time_to_success, success_times

LABELS = {
    "adelta": "Aδ (ours)",
    "ad": "AD",
    "tanh": "tanh + AD",
    "nsga2": "NSGA-II",
    "cmaes": "CMA-ES",
}
METHODS = tuple(LABELS)
GRADIENT_METHODS = ("adelta", "ad", "tanh")
DEFAULT_BUDGET_FACTOR = 1.0  # equal wall time
DEFAULT_SHARPNESS = 10.0  # K of the tanh baseline's smooth_waveforms
ITERS_HEADROOM = 10  # a gradient baseline may take up to this x iters inside its time budget


class SynthCompareInterrupted(RunInterrupted, AudioError):
    """Ctrl-C during a synth compare; the methods finished so far were written out."""


@dataclass
class MethodOutcome:
    """One method's restarts, judged on the read-out sharp synth."""

    name: str
    restart_distance: np.ndarray  # (R,) relative distance of each restart's read-out result
    times: np.ndarray  # (rows, R) seconds since each restart began
    distances: np.ndarray  # (rows, R) best recorded relative distance so far (nan: stopped)
    total: np.ndarray  # (R,) seconds each restart ran
    evaluations: int  # renders (a gradient step counts one)
    wall_seconds: float
    restart_params: list
    best_params: dict = field(default_factory=dict)
    best_audio: np.ndarray | None = None
    extra: dict = field(default_factory=dict)

    @property
    def label(self) -> str:
        return LABELS[self.name]

    @property
    def best_restart(self) -> int:
        finite = np.where(np.isfinite(self.restart_distance), self.restart_distance, np.inf)
        return int(np.argmin(finite))

    @property
    def best_distance(self) -> float:
        return (
            float(np.nanmin(self.restart_distance))
            if np.isfinite(self.restart_distance).any()
            else math.inf
        )

    def success(self, threshold: float) -> dict:
        """Successes, their times (first logged time below `threshold`, else the restart's
        total when only the read-out got there) and the expected time to success."""
        ok = np.nan_to_num(self.restart_distance, nan=np.inf) < threshold
        logged = success_times(self.times, self.distances, threshold)
        when = np.where(ok, np.where(np.isfinite(logged), logged, self.total), np.nan)
        return {
            "succeeded": int(ok.sum()),
            "restarts": int(len(ok)),
            "median_time_to_success_s": float(np.median(when[ok])) if ok.any() else None,
            "expected_time_to_success_s": finite_or_none(
                expected_time_to_success(when, self.total)
            ),
            "success_times_s": [finite_or_none(t) for t in when],
        }


@dataclass
class SynthCompareResult:
    """Every method's outcome, the shared threshold and budget, pitch and files."""

    synth: str
    target: Target
    settings: dict
    threshold: float
    budget_seconds: float
    silence_distance: float
    outcomes: dict  # method -> MethodOutcome, in METHODS order
    target_f0: float | None = None
    files: dict = field(default_factory=dict)

    def summary(self) -> dict:
        methods = {}
        for name, run in self.outcomes.items():
            best = run.best_params
            f0 = (
                estimate_f0(run.best_audio, self.target.rate)
                if run.best_audio is not None
                else None
            )
            methods[name] = {
                "label": run.label,
                "best_distance": finite_or_none(run.best_distance),
                "best_restart": run.best_restart,
                **run.success(self.threshold),
                "evaluations": run.evaluations,
                "wall_seconds": run.wall_seconds,
                "restart_seconds": [float(t) for t in run.total],
                "restart_distance": [finite_or_none(d) for d in run.restart_distance],
                "waveforms": _waveforms(best),
                "f0_hz": f0,
                "pitch": pitch_verdict(f0, self.target_f0),
                **run.extra,
            }
        return {
            "synth": self.synth,
            "target": self.target.path,
            "rate": self.target.rate,
            "samples": int(len(self.target.audio)),
            "target_notes": list(self.target.notes),
            "target_f0_hz": self.target_f0,
            "settings": self.settings,
            "distance": "multi-resolution spectral L2 (windows "
            f"{self.settings['windows']}) / the same distance of silence",
            "silence_distance": self.silence_distance,
            "threshold": self.threshold,
            "budget_seconds": self.budget_seconds,
            "methods": methods,
        }


def silence_distance(loss: SpectralLoss) -> float:
    """The distance of silence from the target: its magnitude is MAG_EPS in every bin
    (`losses.magnitude`), so each window's spectral L2 is mean((MAG_EPS - |T|)²)."""
    return float(sum(np.mean((MAG_EPS - ts.mag.astype(np.float64)) ** 2) for ts in loss.spectra))


def _waveforms(params: dict) -> dict:
    from dirax.audio.synth import waveforms

    return waveforms(params) if params else {}


def parse_methods(methods, synth=None) -> tuple[str, ...]:
    """None (all; tanh only for the FM synth), "a,b" or names -> METHODS order, adelta always
    included (it sets the budget). AudioError on unknown names, or tanh for another synth."""
    fm = synth is None or hasattr(synth, "options")
    if methods is None:
        return tuple(m for m in METHODS if fm or m != "tanh")
    names = parse_method_names(methods, METHODS, always=("adelta",), error=AudioError)
    if "tanh" in names and not fm:
        raise AudioError(
            "the tanh baseline smooths the FM synth's waveforms (fm_synth(smooth_waveforms=K)); "
            f"{getattr(synth, 'name', synth)!r} is another program: leave tanh out of --methods"
        )
    return names


def compare(
    synth,
    target,
    *,
    methods=None,
    restarts: int = 8,
    iters: int = 200,
    seed: int = 0,
    budget_factor: float = DEFAULT_BUDGET_FACTOR,
    threshold: float | None = None,
    sharpness: float = DEFAULT_SHARPNESS,
    population: int = NSGA2_POPULATION,
    rate: int | None = None,
    windows=WINDOWS,
    out=None,
    progress: bool = True,
) -> SynthCompareResult:
    """Run Aδ and the chosen baselines (`methods`: None for all, or names of METHODS) on
    `synth` against `target` (a path, a `Target` or a 1-D array at the synth's rate) at equal
    wall time (`budget_factor` x ours' loop time). `threshold`: the success threshold on the
    relative distance (default SUCCESS_FACTOR x the least over every restart); `sharpness`:
    K of the tanh baseline; `population`: NSGA-II's population (and CMA-ES's). With `out`,
    writes summary.json, table.md, convergence.png and best_METHOD.wav there."""
    names = parse_methods(methods, synth)
    _check(restarts, iters, budget_factor, threshold, population)
    working_rate = rate if rate is not None else getattr(synth, "rate", DEFAULT_RATE)
    target = target_of(target, int(working_rate), max(windows))
    say = _Say(progress)
    for note in target.notes:
        say(note)
    settings = {"methods": list(names), "restarts": restarts, "iters": iters, "seed": seed}
    settings |= {"budget_factor": float(budget_factor), "windows": list(windows)}
    settings |= {"tanh_sharpness": float(sharpness), "population": int(population)}
    runner = _Runner(synth, target, settings, say)
    try:
        for k, name in enumerate(names, start=1):
            say(f"[{k}/{len(names)}] {LABELS[name]}: running" + runner.budget_note())
            outcome = runner.run(name)
            say(
                f"[{k}/{len(names)}] {LABELS[name]}: best distance {outcome.best_distance:.4g}, "
                f"{outcome.wall_seconds:.1f} s, {outcome.evaluations} renders"
            )
    except (KeyboardInterrupt, AudioFitInterrupted):
        if runner.outcomes and out is not None:
            write_outputs(out, runner.result(threshold))
        kept = f"; the methods finished so far are in {out}" if runner.outcomes and out else ""
        raise SynthCompareInterrupted(f"synth-compare interrupted{kept}") from None
    result = runner.result(threshold)
    if out is not None:
        result.files = write_outputs(out, result)
    return result


def _check(restarts, iters, budget_factor, threshold, population) -> None:
    for name, value, low in (
        ("restarts", restarts, 1),
        ("iters", iters, 1),
        ("population", population, 4),
    ):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
            raise AudioError(f"{name} must be an integer >= {low}, got {value!r}")
    for name, value in (("the budget factor", budget_factor), ("the threshold", threshold)):
        if value is None and name == "the threshold":
            continue
        number = isinstance(value, int | float | np.floating) and not isinstance(value, bool)
        if not number or not math.isfinite(value) or value <= 0:
            raise AudioError(f"{name} must be a finite number > 0, got {value!r}")


class _Say:
    def __init__(self, enabled: bool):
        self.enabled = enabled

    def __call__(self, message: str) -> None:
        if self.enabled:
            print(f"dirax synth-compare: {message}", file=sys.stderr, flush=True)


class _Runner:
    """Runs the methods in order: adelta first (it fixes the budget and the λ), then each
    baseline under them; judges every result on the read-out sharp synth."""

    def __init__(self, synth, target: Target, settings: dict, say):
        self.synth, self.target, self.settings, self.say = synth, target, settings, say
        self.samples = len(target.audio)
        self.loss = SpectralLoss.of(target.audio, target.rate, settings["windows"])
        self.silence = silence_distance(self.loss)
        self.budget: float | None = None
        self.evaluator: ReadoutEvaluator | None = None
        self.outcomes: dict[str, MethodOutcome] = {}

    def budget_note(self) -> str:
        return "" if self.budget is None else f" (budget {self.budget:.3g} s)"

    def run(self, name: str) -> MethodOutcome:
        outcome = self._gradient(name) if name in GRADIENT_METHODS else self._search(name)
        best = outcome.restart_params[outcome.best_restart]
        outcome.best_params = best
        outcome.best_audio = SynthModel(self.synth, self.samples, "ad").sound(best)
        self.outcomes[name] = outcome
        return outcome

    def _fit(self, synth, method: str, **options):
        s = self.settings
        return fit(
            synth,
            self.target,
            restarts=s["restarts"],
            seed=s["seed"],
            method=method,
            progress=self.say.enabled,
            windows=tuple(s["windows"]),
            **options,
        )

    def _gradient(self, name: str) -> MethodOutcome:
        s = self.settings
        if name == "adelta":
            result = self._fit(self.synth, "adelta", iters=s["iters"])
            self.budget = max(1e-3, s["budget_factor"] * result.wall_seconds)
            self.loss = self.loss.with_weights(result.weights)
        else:
            synth = self.synth
            if name == "tanh":
                from dirax.audio.synth import fm_synth

                options = self.synth.options.to_dict() | {"smooth_waveforms": s["tanh_sharpness"]}
                synth = fm_synth(options, rate=self.synth.rate, duration=self.synth.duration)
            result = self._fit(
                synth, "ad", iters=s["iters"] * ITERS_HEADROOM, time_limit=self.budget
            )
        terms = result.restart_terms
        if name == "tanh":  # judged on the sharp synth, read out
            evaluator = self._evaluator()
            terms = evaluator.terms(evaluator.free_of(_vectors(evaluator, result.restart_params)))
        history = result.history
        logged = distance_of(history["terms"]) / self.silence  # (I, R), nan once stopped
        with np.errstate(invalid="ignore"):
            best_so_far = np.fmin.accumulate(np.where(np.isfinite(logged), logged, np.inf), axis=0)
        best_so_far = np.where(np.isfinite(logged), best_so_far, np.nan)
        return MethodOutcome(
            name=name,
            restart_distance=distance_of(terms) / self.silence,
            times=np.asarray(history["time"], np.float64),
            distances=best_so_far,
            total=np.asarray(history["time"][-1], np.float64)
            if len(history["time"])
            else np.zeros(s["restarts"]),
            evaluations=int(np.isfinite(np.asarray(history["loss"])).sum()),
            wall_seconds=float(result.wall_seconds),
            restart_params=result.restart_params,
            extra={"iterations": int(len(history["iteration"])), "restart_status": result.status},
        )

    def _evaluator(self) -> ReadoutEvaluator:
        if self.evaluator is None:
            self.say(
                f"compiling the read-out evaluator ({self.settings['population']} points a batch)"
            )
            self.evaluator = ReadoutEvaluator(
                self.synth, self.loss, self.samples, self.settings["population"]
            )
        return self.evaluator

    def _search(self, name: str) -> MethodOutcome:
        from tqdm.auto import tqdm

        s = self.settings
        evaluator = self._evaluator()
        evaluator.weights = np.asarray(self.loss.weights, np.float64)  # ours' λ
        rng = np.random.default_rng(s["seed"])  # the fits' starts (ParamSpace.random_inits)
        starts = evaluator.space.to_u(evaluator.space.random_inits(s["restarts"], rng))
        seconds = self.budget / s["restarts"]
        renders = evaluator.renders
        with tqdm(
            total=s["restarts"], disable=not self.say.enabled, unit="restart", desc=LABELS[name]
        ) as bar:
            search = run_search(
                name, evaluator, starts, seconds, s["seed"], progress=lambda r: bar.update(1)
            )
        times, distances, total = search.tables()
        params = [evaluator.params_of(x) for x in search.best_x]
        terms = evaluator.terms(np.stack(search.best_x))
        extra = {"seconds_per_restart": seconds}
        if search.pareto:
            extra["pareto_sizes"] = [int(len(x)) for x, _ in search.pareto]
        return MethodOutcome(
            name=name,
            restart_distance=distance_of(terms) / self.silence,
            times=times,
            distances=distances / self.silence,
            total=total,
            evaluations=int(evaluator.renders - renders - len(search.best_x)),
            wall_seconds=float(total.sum()),
            restart_params=params,
            extra=extra,
        )

    def result(self, threshold: float | None) -> SynthCompareResult:
        least = min((o.best_distance for o in self.outcomes.values()), default=math.inf)
        chosen = threshold if threshold is not None else SUCCESS_FACTOR * least
        settings = self.settings | {
            "threshold_rule": "given"
            if threshold is not None
            else f"{SUCCESS_FACTOR:g} x the least distance"
        }
        return SynthCompareResult(
            synth=getattr(self.synth, "name", "synth"),
            target=self.target,
            settings=settings,
            threshold=float(chosen),
            budget_seconds=float(self.budget or 0.0),
            silence_distance=self.silence,
            outcomes=dict(self.outcomes),
            target_f0=estimate_f0(self.target.audio, self.target.rate),
        )


def _vectors(evaluator: ReadoutEvaluator, params: list) -> np.ndarray:
    space = evaluator.space
    return np.stack([space.to_u(space.from_dict(p)) for p in params])


# --- outputs ---------------------------------------------------------------------------------


def _seconds(value) -> str:
    return "×" if value is None else f"{value:.3g}"


def markdown_table(result: SynthCompareResult) -> str:
    """A Table 3.2-style markdown table of every method, with a short legend."""
    s = result.settings
    summary = result.summary()
    lines = [
        f"# dirax synth-compare: {result.synth} against {result.target.path or 'a target'}",
        "",
        f"{s['restarts']} restarts, ours {s['iters']} iterations, seed {s['seed']}. Budget of "
        f"each baseline: {s['budget_factor']:g} x ours' loop time = {result.budget_seconds:.3g} s "
        f"(gradient-free: {result.budget_seconds / s['restarts']:.3g} s per restart). Success: a "
        f"relative distance below {result.threshold:.4g} ({s['threshold_rule']}).",
        "",
        "| Method | Succeeded | Median time to success (s) | Exp. time to success (s) | Best "
        "distance | Renders | Loop (s) | Carrier | f0 (Hz) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for row in summary["methods"].values():
        f0 = row["f0_hz"]
        lines.append(
            f"| {row['label']} | {row['succeeded']}/{row['restarts']} | "
            f"{_seconds(row['median_time_to_success_s'])} | "
            f"{_seconds(row['expected_time_to_success_s'])} | "
            f"{_seconds(row['best_distance'])} | {row['evaluations']} | "
            f"{row['wall_seconds']:.3g} | "
            f"{row['waveforms'].get('carrier', '-')} | "
            f"{'-' if f0 is None else f'{f0:.1f}'} ({row['pitch']}) |"
        )
    target_f0 = result.target_f0
    legend = (
        "Distance: multi-resolution spectral L2 of the read-out result (every sigma 0, the "
        "sharp synth) over the same distance of silence (1 = silence). Times: seconds of compute "
        "per restart, compile excluded; ×: never succeeded. Renders: forward renders (a gradient "
        f"step counts one). f0: YIN estimate of the best result; target "
        f"{'-' if target_f0 is None else f'{target_f0:.1f}'} Hz."
    )
    return "\n".join([*lines, "", legend, ""])


def write_outputs(out_dir, result: SynthCompareResult) -> dict[str, Path]:
    """summary.json, table.md, convergence.png and best_METHOD.wav into `out_dir`."""
    from dirax.audio.wav import write_like_source

    out = Path(out_dir)
    rundir.before_write(out)  # a --force claim on `out`: the earlier run goes now
    out.mkdir(parents=True, exist_ok=True)
    files: dict[str, Path] = {}
    for name, run in result.outcomes.items():
        if run.best_audio is not None:
            files[f"best_{name}.wav"] = write_like_source(
                out / f"best_{name}.wav", run.best_audio, result.target
            )
    files["table.md"] = rundir.write_text(out / "table.md", markdown_table(result))
    runs = {
        run.label: (
            run.times,
            run.distances,
            run.success(result.threshold)["median_time_to_success_s"],
        )
        for run in result.outcomes.values()
        if np.isfinite(run.distances).any()
    }
    files["convergence.png"] = out / "convergence.png"
    if runs:
        title = f"{result.synth}: {result.settings['restarts']} restarts, equal wall time"
        report.plot_convergence(files["convergence.png"], runs, result.threshold, title)
    files["summary.json"] = out / "summary.json"
    summary = result.summary() | {"files": {k: str(v) for k, v in files.items()}}
    report.write_json(files["summary.json"], json_safe(summary))
    return files


__all__ = [
    "DEFAULT_BUDGET_FACTOR",
    "LABELS",
    "METHODS",
    "MethodOutcome",
    "SynthCompareInterrupted",
    "SynthCompareResult",
    "compare",
    "markdown_table",
    "parse_methods",
    "write_outputs",
]
