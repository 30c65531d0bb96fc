"""`dx.fit`: one fit from a program and a target to a FitResult, with progress, checkpoints,
resume, pruning and the output files. The user-facing layer over `optimize.fit` (the
batched loop), `optimize.checkpoint` and `optimize.report`; `dirax fit` is a thin CLI on top.

Before anything compiles, the request is checked: a 2-D program of scalar or vec2-4 output
(`optimize.channels` says what each shape is compared with), a finite target. The phases
are marked for `optimize.interrupts`: compiling and computing the results may end at once
on Ctrl-C, the loop stops between iterations with a checkpoint, writes finish first. A fit
whose restarts all went NaN ends with a FitError naming the first node (`optimize.nonfinite`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dirax.errors import FitError, ImageError, RunInterrupted
from dirax.optimize import checkpoint, interrupts, nonfinite, report
from dirax.optimize.budget import check_fit_memory
from dirax.optimize.channels import ChannelMatch
from dirax.optimize.fit import (
    FitConfig,
    FitState,
    Objective,
    best_restart,
    clean_best,
    compile_step,
    fit_model,
    history_arrays,
    initial_state,
    psnr_of_mse,
    run_loop,
)
from dirax.optimize.images import check_finite, default_size, load_target, psnr, resize
from dirax.optimize.prune import prune as prune_components
from dirax.optimize.space import ParamSpace, resampled
from dirax.optimize.success import SUCCESS_FACTOR, summarize

if TYPE_CHECKING:
    from dirax.program import Program


class FitInterrupted(RunInterrupted, FitError):
    """The fit was interrupted (Ctrl-C); a checkpoint was written to resume from."""


@dataclass
class FitResult:
    """What a fit found. `params` are the best restart's clean parameters (no noise scales)
    of `program` (pruned when components were removed); `image` renders them at the fit
    size; `times`/`errors` are (iterations, restarts) tables of each restart's clock and
    recorded full-resolution MSE (nan once it stopped). `image`, `initial` and `target` are
    (H, W, 3) pictures of what the fit compared (`comparison`: a scalar program's grey, a
    vec4 one's RGBA over the background, ...); `mse` is measured on the compared values."""

    program: Program
    params: dict
    image: np.ndarray
    initial: np.ndarray
    target: np.ndarray
    config: FitConfig
    best_restart: int
    mse: float  # of `image` (config.result_supersample^2 samples per pixel)
    mse_1spp: float  # the same parameters at one sample per pixel, as the fit saw them
    removed: tuple[str, ...]
    times: np.ndarray
    errors: np.ndarray
    history: dict
    status: list[str]
    restart_mse: list[float]
    wall_seconds: float
    restart_seconds: np.ndarray  # (restarts,) compute time each restart ran
    success: dict = field(default_factory=dict)
    files: dict = field(default_factory=dict)
    comparison: str = "rgb"  # ChannelMatch.kind: rgb, grey, rg, rgba or over

    @property
    def psnr(self) -> float:
        return psnr_of_mse(self.mse)

    def summary(self) -> dict:
        finite = [m if math.isfinite(m) else None for m in self.restart_mse]
        return {
            "program": self.program.name,
            "best_mse": self.mse,
            "psnr_db": self.psnr if math.isfinite(self.psnr) else None,
            "result_supersample": self.config.result_supersample,
            "mse_1spp": self.mse_1spp,
            "psnr_1spp_db": _finite(psnr_of_mse(self.mse_1spp)),
            "best_restart": self.best_restart,
            "removed_components": list(self.removed),
            "wall_seconds": self.wall_seconds,
            "iterations": int(len(self.history["iteration"])),
            "restart_status": self.status,
            "restart_best_mse": finite,
            "restarts_dropped": [i for i, s in enumerate(self.status) if s == "dropped"],
            "success": self.success,
            "compared_as": self.comparison,
            "config": self.config.to_json(),
        }


def _finite(value: float):
    return value if math.isfinite(value) else None


def target_array(target, size, keep_alpha: bool = False) -> np.ndarray:
    """A target given as a path or an array -> (H, W, 3) float32 at `size` (or its default);
    (H, W, 4) straight RGBA with `keep_alpha` when it has alpha. NaN/Inf are refused."""
    if isinstance(target, (str, Path)):
        return check_finite(load_target(target, size, keep_alpha=keep_alpha))
    image = np.asarray(target, dtype=np.float32)
    if image.ndim == 2:
        image = np.repeat(image[..., None], 3, axis=-1)
    if image.ndim != 3 or image.shape[-1] not in (3, 4) or min(image.shape[:2]) < 2:
        raise ImageError(f"a target array must be (H, W, 3) with H, W >= 2, got {image.shape}")
    check_finite(image)
    if image.shape[-1] == 4 and not keep_alpha:
        image = image[..., :3] * image[..., 3:] + (1.0 - image[..., 3:])
    return resize(image, tuple(size) if size else default_size(image.shape))


def _fingerprint(program, target, config: FitConfig) -> dict:
    digest = hashlib.sha256(np.round(target * 255).astype(np.uint8).tobytes()).hexdigest()
    keep = ("size", "iters", "restarts", "seed", "method", "random_variables", "alternations")
    settings = {k: v for k, v in config.to_json().items() if k in keep}
    return {"program": program.name, "target_sha256": digest[:16], **settings}


def _bar(total, initial, enabled):
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=initial, disable=not enabled, unit="it", dynamic_ncols=True)


@dataclass(frozen=True)
class FitOptions:
    """What `fit` is asked beside the program and the target (its keywords, same defaults);
    `config_options` holds the other keyword options, which go to `FitConfig`."""

    size: tuple[int, int] | None = None
    restarts: int = 16
    iters: int = 2000
    seed: int = 0
    method: str = "adelta"
    random_variables: bool = True
    out: object = None
    resume: bool = False
    prune: bool = True
    progress: bool = True
    threshold: float | None = None
    init: object = None
    max_memory: object = None  # bytes or '30G'; None: the memory available (optimize.budget)
    config_options: dict = field(default_factory=dict)


class _Progress:
    """The fit's messages and its progress bar. Messages go to stdout until the bar exists,
    then through it, so that they do not break its line."""

    def __init__(self, enabled: bool, config: FitConfig):
        self.enabled = enabled
        self.config = config
        self.bar: Any = None  # the tqdm bar once open() ran (tqdm ships no type hints)

    def log(self, message):
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.write(f"dirax fit: {message}")
        else:  # flushed: a pipe reader (or a user about to press Ctrl-C) sees it now
            print(f"dirax fit: {message}", flush=True)

    def open(self, state: FitState):
        self.bar = _bar(self.config.iters, state.iteration, self.enabled)

    def show(self, state, loss, mse):
        running = state.status == FitState.RUNNING
        best = float(np.min(state.best_mse))
        median = np.median(loss[running]) if running.any() else np.nan
        quality = f"{best:.4g} ({psnr_of_mse(best):.1f} dB)" if math.isfinite(best) else "none yet"
        self.bar.set_postfix_str(
            f"stage {state.stage_index + 1} | restarts {int(running.sum())}/{self.config.restarts} "
            f"running | loss {median:.4g} | best mse {quality}",
            refresh=False,
        )
        self.bar.update(1)


def fit(
    program,
    target,
    *,
    size=None,
    restarts: int = 16,
    iters: int = 2000,
    seed: int = 0,
    method: str = "adelta",
    random_variables: bool = True,
    out=None,
    resume: bool = False,
    prune: bool = True,
    progress: bool = True,
    threshold: float | None = None,
    init=None,
    max_memory=None,
    **options,
) -> FitResult:
    """Fit `program`'s parameters to `target` (an image path or an (H, W, 3) array in [0, 1]).

    `size` (width, height) is the render size (default: the target's, capped at 480 wide).
    `restarts` random initialisations run as one vmapped batch for up to `iters` iterations.
    With `out`, outputs and checkpoints go there; `resume=True` continues from out's
    checkpoint. `threshold` sets the success threshold (default 2x the best error found).
    `init` starts the restarts from given values instead of random draws: a dict name ->
    value (names may include noise scales `<name>__scale`; names left out are drawn) or a
    list of dicts, cycled over the restarts, repeats perturbed (`ParamSpace.inits_from`).
    `max_memory` (bytes or '30G'; default: the memory available) refuses a fit whose
    estimate (`optimize.budget`) exceeds it. Other keyword options go to `FitConfig`
    (learning_rate, schedule, fd_step, ...).
    """
    request = FitOptions(
        size=size,
        restarts=restarts,
        iters=iters,
        seed=seed,
        method=method,
        random_variables=random_variables,
        out=out,
        resume=resume,
        prune=prune,
        progress=progress,
        threshold=threshold,
        init=init,
        max_memory=max_memory,
        config_options=options,
    )
    return fit_with(program, target, request)


def fit_with(program, target, options: FitOptions) -> FitResult:
    """`fit` with its keywords gathered in `options`: check, compile, run, report."""
    _check_request(program, options)
    # before the target is resized to a given size, else once it has its own
    check_fit_memory(program, options.size, options)
    target = target_array(target, options.size, keep_alpha=program.output_size == 4)
    config = _fit_config(options, (target.shape[1], target.shape[0]))
    if options.size is None:
        check_fit_memory(program, config.size, options)
    progress = _Progress(options.progress, config)
    with interrupts.abandonable(_stop_note(options, "compiling the fit's step")):
        view, model = fit_model(program, config)
        objective = Objective(model, target, config)
        fingerprint = _fingerprint(program, target, config)
        state = _start_state(objective, options, fingerprint)
        if objective.match.note:
            progress.log(objective.match.note)
        progress.log(_compile_message(program, config, objective, model is not view))
        step = compile_step(objective, state, progress.log)
    state = _run(objective, state, step, progress, options.out, fingerprint)
    if (state.status == FitState.DROPPED).all():
        raise FitError(_all_dropped_message(objective, model, state, options.out))
    threshold, prune = options.threshold, options.prune
    with interrupts.abandonable(_stop_note(options, "computing the fit's results", done=True)):
        result = _result(program, view, objective, state, config, threshold, prune, progress.log)
    if options.out is not None:
        with interrupts.held():
            result.files = report.write_outputs(options.out, result)
    return result


def _check_request(program, options: FitOptions) -> None:
    """What can be refused before the target is read and anything compiles."""
    if len(program.axes) != 2:
        raise FitError(
            f"fit matches an image: it needs a 2-D program over x, y (dx.program(..., "
            f"axes=('x', 'y'))), and {program.name!r} has the axes {tuple(program.axes)}. "
            "Render it over a 2-D grid to fit it"
        )
    if program.output_size not in (0, 2, 3, 4):
        raise FitError(
            f"fit compares a scalar, vec2, vec3 or vec4 program with an image; "
            f"{program.name!r} returns {program.output_size} values per pixel"
        )
    if not program.params:
        raise FitError(f"program {program.name!r} has no parameters to fit")
    if options.resume and options.out is None:
        raise FitError("resume needs the output directory of the fit to continue (out=...)")


def _stop_note(options: FitOptions, doing: str, done: bool = False) -> str:
    """What a stop while `doing` leaves (the line `dirax fit` prints on Ctrl-C then)."""
    out = options.out
    if out is None:
        return f"{doing}; nothing was kept (no output folder)"
    if done:
        return f"{doing}; the loop's checkpoint is in {out}: --resume {out} writes them"
    if options.resume:
        return f"{doing}; {out}/{checkpoint.CHECKPOINT} is as it was: --resume {out}"
    return f"{doing}; nothing was written"


def _all_dropped_message(objective, model, state: FitState, out) -> str:
    """Every restart went NaN/Inf: which node did first, and where the checkpoint is."""
    why = nonfinite.explain(objective, model, state).rstrip(".")
    kept = f" The checkpoint in {out} holds the fit up to there." if out is not None else ""
    return (
        f"every restart's loss or gradient turned NaN/Inf, so there is no result to "
        f"report. The first was {why}.{kept}"
    )


def _fit_config(options: FitOptions, size: tuple[int, int]) -> FitConfig:
    """The validated FitConfig of a fit at `size` (the target's); unknown options refused."""
    restarts = options.restarts
    if isinstance(restarts, (int, np.integer)) and restarts < 1:
        raise FitError(f"restarts must be at least 1, got {restarts}")
    known = {f.name for f in dataclasses.fields(FitConfig)} - {"size"}
    unknown = sorted(set(options.config_options) - known)
    if unknown:
        raise FitError(f"fit() got unknown options {unknown}; valid options: {sorted(known)}")
    return FitConfig(
        size=size,
        iters=options.iters,
        restarts=restarts,
        seed=options.seed,
        method=options.method,
        random_variables=options.random_variables,
        **options.config_options,
    ).validate()


def _start_state(objective: Objective, options: FitOptions, fingerprint: dict) -> FitState:
    """The checkpoint's state when resuming, else the restarts' initial draws (or `init`)."""
    if options.resume:
        return checkpoint.load(options.out, fingerprint, objective)  # checked whole, up front
    config = objective.config
    rng = np.random.default_rng(config.seed)
    if options.init is None:
        inits = objective.space.random_inits(config.restarts, rng)
    else:
        inits = objective.space.inits_from(options.init, config.restarts, rng)
    return initial_state(objective, inits)


def _compile_message(program, config: FitConfig, objective: Objective, noisy: bool) -> str:
    width, height = config.size
    return (
        f"compiling one batched step: {program.name} at {width}x{height}, "
        f"{config.restarts} restarts x {objective.space.size} values, {config.method}"
        + (" with random variables" if noisy else "")
    )


def _run(objective, state, step, progress: _Progress, out, fingerprint) -> FitState:
    """The loop under a progress bar; Ctrl-C stops it with a checkpoint (when `out`)."""
    progress.open(state)
    saver = None
    if out is not None:

        def saver(s):  # a stop waits until the checkpoint is whole
            with interrupts.held():
                checkpoint.save(out, s, fingerprint)

    try:
        with interrupts.StopOnSignal() as stop:
            state = run_loop(
                objective, state, progress.show, saver, progress.log, stop.requested, step
            )
    except KeyboardInterrupt:
        progress.bar.close()
        if saver is None:
            raise FitInterrupted(
                "fit interrupted; no --out was given, so nothing was kept"
            ) from None
        saver(state)
        raise FitInterrupted(
            f"fit interrupted at iteration {state.iteration}; a checkpoint is in {out}. "
            f"Continue with --resume {out}"
        ) from None
    progress.bar.close()
    if saver is not None:
        saver(state)
    return state


def _result(program, view, objective, state, config, threshold, prune, log):
    space = objective.space
    match: ChannelMatch = objective.match
    target = match.target
    base_space = ParamSpace.of(view)
    best = best_restart(state)
    theta = clean_best(space, base_space, state.best_u[best])
    params = base_space.to_json(theta)
    initial = clean_best(space, base_space, state.init_u[best])
    width, height = config.size

    def render(prog, values, k=1):
        """prog at the fit size, as compared (`match`); with k > 1, k x k samples per pixel
        averaged (a box filter)."""
        view = resampled(prog, (width * k, height * k))
        image = np.asarray(match.compared(view.render(width * k, height * k, values)))
        return image.reshape(height, k, width, k, -1).mean(axis=(1, 3)) if k > 1 else image

    def error(prog, values):
        return float(np.mean((render(prog, values) - target) ** 2))

    removed: tuple[str, ...] = ()
    fitted = program
    if prune and getattr(program, "components", ()):
        pruned = prune_components(program, params, error)
        removed = tuple(pruned.removed)
        if removed:
            fitted = pruned.program
            log(f"pruned components that did not lower the error: {', '.join(removed)}")
    mse_1spp = error(fitted, params)
    # the fit samples each pixel once; the result picture is supersampled so that it can be
    # compared with an antialiased target (its PSNR is reported beside the 1-sample one)
    k = config.result_supersample
    image = render(fitted, params, k)
    mse = float(np.mean((image - target) ** 2))
    history = history_arrays(state)
    times = np.asarray(history["time"], dtype=np.float64).reshape(-1, config.restarts)
    errors = np.asarray(history["mse"], dtype=np.float64).reshape(-1, config.restarts)
    status_names = {0: "finished", 1: "stalled", 2: "dropped"}
    floor = float(np.min(np.where(state.status == 2, np.inf, state.best_mse)))
    chosen = threshold if threshold is not None else SUCCESS_FACTOR * floor
    return FitResult(
        program=fitted,
        params=params,
        image=match.picture(image),
        initial=match.picture(render(program, base_space.to_json(initial), k)),
        target=match.picture(target),
        config=config,
        best_restart=best,
        mse=mse,
        mse_1spp=mse_1spp,
        removed=removed,
        times=times,
        errors=errors,
        history=history,
        status=[status_names[int(s)] for s in state.status],
        restart_mse=[float(m) for m in state.best_mse],
        wall_seconds=float(state.wall),
        restart_seconds=np.asarray(state.clock, dtype=np.float64),
        success=summarize(times, errors, state.clock, chosen),
        comparison=match.kind,
    )


__all__ = ["FitInterrupted", "FitOptions", "FitResult", "fit", "fit_with", "psnr"]
