"""`dx.audio.fit`: match a synth's parameters to a target sound (dissertation ch. 4).

The top of the audio pipeline, beside `dx.fit` for images. Reads the target (`audio.wav`:
mono, resampled, normalised), builds the §4.3.2 loss (`audio.losses`), runs the batched loop
(`audio.procedure`) under a progress bar with Ctrl-C checkpoints, reads every restart out
deterministically (score spreads 0), applies the §4.3.3 selection (`audio.select`) and, with
`out`, writes best.wav, best_2..4.wav, params.json, spectrograms.png, convergence.png,
history.csv and summary.json (`audio.report`).
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from dirax.audio import finetune as onset_finetune
from dirax.audio.finetune import FinetuneResult
from dirax.audio.losses import TERMS, WINDOWS, DeepFeatureLoss, SpectralLoss
from dirax.audio.procedure import (
    DROPPED,
    RUNNING,
    STATUS_NAMES,
    TERMINATED,
    AudioFitConfig,
    LoopHooks,
    LoopState,
    Objective,
    SynthModel,
    history_arrays,
    initial_state,
    load_checkpoint,
    run_loop,
    save_checkpoint,
)
from dirax.audio.select import select_results
from dirax.audio.wav import DEFAULT_RATE, Target, load_target, prepare_target
from dirax.errors import AudioError, FitError, RunInterrupted
from dirax.optimize import interrupts


class AudioFitInterrupted(RunInterrupted, AudioError):
    """The synth fit was interrupted (Ctrl-C); a checkpoint was written to resume from."""


@dataclass
class AudioFitResult:
    """What a synth fit found. `params` are the best selected restart's deterministic
    parameters (every score spread 0), `audio` its time-domain render at the working rate;
    `selected` the restarts of best.wav, best_2.wav, ... in order, with their `selected_params`
    and `selected_audio`; `restart_terms` (R, 3, windows) every restart's read-out loss terms;
    `times`/`losses` (iterations, restarts) each restart's clock and weighted loss (nan once
    it stopped)."""

    synth: object
    params: dict
    audio: np.ndarray
    target: Target
    config: AudioFitConfig
    best_restart: int
    selected: list[int]
    selected_params: list[dict]
    selected_audio: list[np.ndarray]
    restart_terms: np.ndarray
    restart_score: np.ndarray
    status: list[str]
    weights: np.ndarray
    times: np.ndarray
    losses: np.ndarray
    history: dict
    wall_seconds: float
    rendered_terms: np.ndarray  # (3, windows) of `audio` itself (time-domain filters)
    files: dict = field(default_factory=dict)
    finetuned: FinetuneResult | None = None  # the §4.4.5 finetune of the best result
    restart_params: list = field(default_factory=list)  # every restart's read-out params

    @property
    def loss(self) -> float:
        """The best result's λ-weighted loss over every window, as the fit optimised it."""
        terms = self.restart_terms[self.best_restart]
        return float(np.dot(self.weights, terms.sum(axis=-1)) / len(TERMS))

    def summary(self) -> dict:
        best = self.restart_terms[self.best_restart]
        return {
            "synth": getattr(self.synth, "name", "synth"),
            "target": self.target.path,
            "rate": self.target.rate,
            "samples": int(len(self.target.audio)),
            "target_notes": list(self.target.notes),
            "best_restart": self.best_restart,
            "selected_restarts": self.selected,
            "best_loss": self.loss,
            "best_terms": _terms_json(best, self.config.windows),
            "rendered_terms": _terms_json(self.rendered_terms, self.config.windows),
            "weights": dict(zip(TERMS, map(float, self.weights), strict=True)),
            "restart_status": self.status,
            "restarts_dropped": [i for i, s in enumerate(self.status) if s == "dropped"],
            "restart_score": [_finite(s) for s in self.restart_score],
            "wall_seconds": self.wall_seconds,
            "iterations": int(len(self.history["iteration"])),
            "config": self.config.to_json(),
            **({"finetune": self.finetuned.summary()} if self.finetuned is not None else {}),
        }


def _finite(value) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def _terms_json(terms: np.ndarray, windows) -> dict:
    return {
        term: {str(w): _finite(terms[i, j]) for j, w in enumerate(windows)}
        for i, term in enumerate(TERMS)
    }


def target_of(target, rate: int, min_samples: int) -> Target:
    """A target given as a path, a `Target` or a 1-D array (at `rate`)."""
    if isinstance(target, Target):
        return target
    if isinstance(target, str | Path):
        return load_target(target, rate, min_samples)
    array = np.asarray(target, dtype=np.float32)
    if array.ndim not in (1, 2):
        raise AudioError(f"a target array is (N,) or (N, channels), got shape {array.shape}")
    return prepare_target(array, rate, rate, min_samples)


def fit(
    synth,
    target,
    *,
    rate: int | None = None,
    restarts: int = 16,
    iters: int = 400,
    seed: int = 0,
    method: str = "adelta",
    out=None,
    resume: bool = False,
    progress: bool = True,
    init=None,
    deep: DeepFeatureLoss | None = None,
    log=None,
    finetune=False,
    **options,
) -> AudioFitResult:
    """Fit `synth`'s parameters to `target` (a sound file path, a `Target`, or a 1-D array).

    `synth` is `dx.audio.fm_synth(...)` or any dirax program over one axis; `rate` the working
    rate (default: the synth's, else 16 kHz); the target is mixed to mono and resampled to it
    (both said in `result.target.notes`). `restarts` random starts (the declared `init=`
    ranges) run as one vmapped batch for up to `iters` Adam iterations, gradients by
    `method` ("adelta" or "ad"). `init` (a dict or a list of dicts) starts restarts from
    given values. With `out`, outputs and checkpoints go there; `resume=True` continues.
    `deep` plugs in a deep-feature loss (off by default). `finetune` (True, or a dict of
    `audio.finetune.finetune` keywords: onset, iters, learning_rate) finetunes the best
    result's onset afterwards (§4.4.5; FM synth only): `result.finetuned`,
    best_finetuned.wav. Other keywords go to `AudioFitConfig` (learning_rate,
    early_termination, terminate_fraction, time_limit, ...).
    """
    working_rate = int(rate if rate is not None else getattr(synth, "rate", DEFAULT_RATE))
    windows = tuple(options.pop("windows", WINDOWS))
    loaded_here = not isinstance(target, Target)  # a caller's Target: its notes were theirs
    target = target_of(target, working_rate, max(windows))
    for note in target.notes if loaded_here else ():
        (log or _printer(progress))(note)
    config = _config(synth, target, restarts, iters, seed, method, windows, options)
    # bad finetune options are refused before any work, not after the fit
    finetune_kw = onset_finetune.finetune_options(finetune, synth)
    if resume and out is None:
        raise AudioError("resume needs the output folder of the fit to continue (out=...)")
    model = SynthModel(synth, config.samples, config.method)
    loss = SpectralLoss.of(target.audio, target.rate, windows, deep=deep)
    fingerprint = _fingerprint(synth, target, config)
    bar = _Progress(progress, config, log)
    objective = Objective(model, loss, config)
    state = _start(objective, init, out, resume, fingerprint)
    objective.loss = loss.with_weights(state.weights)  # calibrated (the selection's λ too)
    bar.log(
        f"compiling one batched step: {getattr(synth, 'name', 'synth')}, {config.restarts} "
        f"restarts x {objective.space.size} values, {config.samples} samples at "
        f"{config.rate} Hz, {config.method}"
    )
    state = _run(objective, state, bar, out, fingerprint)
    result = _result(objective, state, target, config)
    if finetune_kw is not None:
        bar.log(f"finetuning the best result's onset (§4.4.5): {finetune_kw}")
        result.finetuned = onset_finetune.finetune(
            synth, result.params, target, progress=progress, **finetune_kw
        )
    if out is not None:
        from dirax.audio.report import write_outputs

        result.files = write_outputs(out, result)
    return result


def _config(synth, target: Target, restarts, iters, seed, method, windows, options):
    if not getattr(synth, "params", None):
        raise AudioError(f"{getattr(synth, 'name', synth)!r} has no parameters to fit")
    if len(getattr(synth, "axes", ())) != 1:
        raise AudioError(
            f"a synth is a dirax program over one time axis; {getattr(synth, 'name', synth)!r} "
            f"has axes {getattr(synth, 'axes', None)}"
        )
    known = set(AudioFitConfig.__dataclass_fields__) - {"samples", "rate", "windows"}
    unknown = sorted(set(options) - known)
    if unknown:
        raise AudioError(f"fit() got unknown options {unknown}; valid options: {sorted(known)}")
    return AudioFitConfig(
        samples=len(target.audio),
        rate=target.rate,
        iters=iters,
        restarts=restarts,
        seed=seed,
        method=method,
        windows=windows,
        **options,
    ).validate()


def _fingerprint(synth, target: Target, config: AudioFitConfig) -> dict:
    digest = hashlib.sha256(np.round(target.audio * 32767).astype(np.int16).tobytes()).hexdigest()
    to_dict = getattr(getattr(synth, "options", None), "to_dict", None)
    return {
        "synth": getattr(synth, "name", "synth"),
        "options": to_dict() if to_dict is not None else None,
        "target_sha256": digest[:16],
        **{
            k: v
            for k, v in config.to_json().items()
            if k in ("samples", "rate", "iters", "restarts", "seed", "method", "learning_rate")
        },
    }


def _start(objective: Objective, init, out, resume: bool, fingerprint) -> LoopState:
    if resume:
        return load_checkpoint(out, fingerprint)
    config = objective.config
    rng = np.random.default_rng(config.seed)
    space = objective.space
    try:
        inits = (
            space.random_inits(config.restarts, rng)
            if init is None
            else space.inits_from(init, config.restarts, rng)
        )
    except FitError as error:  # ParamSpace's message, as the audio class
        raise AudioError(str(error)) from None
    return initial_state(objective, inits)


def _printer(enabled: bool):
    return (lambda message: print(f"dirax synth-fit: {message}")) if enabled else (lambda m: None)


class _Progress:
    """The fit's messages and progress bar (messages go through the bar once it exists)."""

    def __init__(self, enabled: bool, config: AudioFitConfig, log=None):
        self.enabled, self.config, self.bar, self.extra = enabled, config, None, log

    def log(self, message: str) -> None:
        if self.extra is not None:
            self.extra(message)
        if not self.enabled:
            return
        text = f"dirax synth-fit: {message}"
        (self.bar.write if self.bar is not None else print)(text)

    def open(self, state: LoopState) -> None:
        from tqdm.auto import tqdm

        self.bar = tqdm(
            total=self.config.iters,
            initial=state.iteration,
            disable=not self.enabled,
            unit="it",
            dynamic_ncols=True,
        )

    def show(self, state: LoopState, loss) -> None:
        if self.bar is None:
            return
        running = state.status == RUNNING
        median = float(np.nanmedian(np.where(running, loss, np.nan))) if running.any() else np.nan
        self.bar.set_postfix_str(
            f"restarts {int(running.sum())}/{self.config.restarts} running | loss "
            f"{median:.4g} | best {float(np.min(state.best_loss)):.4g}",
            refresh=False,
        )
        self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _run(objective: Objective, state: LoopState, bar: _Progress, out, fingerprint) -> LoopState:
    def save(state: LoopState) -> None:
        with interrupts.held():  # a signal meanwhile waits until the file is whole
            save_checkpoint(out, state, fingerprint)

    saver = save if out is not None else None
    bar.open(state)
    try:
        with interrupts.StopOnSignal() as stop:
            hooks = LoopHooks(bar.show, bar.log, saver, stop.requested)
            state = run_loop(objective, state, hooks)
    except KeyboardInterrupt:
        bar.close()
        if saver is None:
            raise AudioFitInterrupted(
                "fit interrupted; no --out was given, so nothing was kept"
            ) from None
        saver(state)
        raise AudioFitInterrupted(
            f"fit interrupted at iteration {state.iteration}; a checkpoint is in {out}. "
            f"Continue with --resume {out}"
        ) from None
    bar.close()
    if saver is not None:
        saver(state)
    return state


def _result(objective: Objective, state: LoopState, target: Target, config) -> AudioFitResult:
    """Read every restart's best parameters out deterministically, select, render."""
    model, space, loss = objective.model, objective.space, objective.loss
    if np.all(state.status == DROPPED) and not np.isfinite(state.best_loss).any():
        raise AudioError(
            "every restart's loss went non-finite (NaN/Inf) before a first finite step; check "
            "the synth for divisions by zero or logs of negative values, or lower the learning "
            "rate (learning_rate=...)"
        )
    params = [model.readout(space.to_json(space.to_theta(u))) for u in np.asarray(state.best_u)]
    read_u = np.stack([space.to_u(space.from_dict(p)) for p in params]).astype(np.float32)
    seeds = jnp.zeros(config.restarts, jnp.uint32)
    terms = np.asarray(objective.evaluate(jnp.asarray(read_u), seeds))
    scores = loss.selection_score(terms)
    l2_2048 = terms[:, 0, int(np.argmax(config.windows))]
    eligible = (state.status != TERMINATED) & np.isfinite(state.best_loss)
    selected = select_results(l2_2048, scores, eligible)
    if not selected:  # every eligible one non-finite: fall back to any finite restart
        selected = select_results(l2_2048, scores, np.isfinite(state.best_loss))
    if not selected:
        raise AudioError("no restart produced a finite sound; see the dropped restarts above")
    selected_params = [_json_params(params[i], model.synth) for i in selected]
    selected_audio = [model.sound(p) for p in selected_params]
    rendered = np.asarray(loss.terms(jnp.asarray(selected_audio[0])))
    history = history_arrays(state)
    return AudioFitResult(
        synth=model.synth,
        params=selected_params[0],
        audio=selected_audio[0],
        target=target,
        config=config,
        best_restart=selected[0],
        selected=selected,
        selected_params=selected_params,
        selected_audio=selected_audio,
        restart_terms=terms,
        restart_score=scores,
        status=[STATUS_NAMES[int(s)] for s in state.status],
        weights=np.asarray(loss.weights),
        times=np.asarray(history["time"], np.float64),
        losses=np.asarray(history["loss"], np.float64),
        history=history,
        wall_seconds=float(state.wall),
        rendered_terms=rendered,
        restart_params=[_json_params(p, model.synth) for p in params],
    )


def _json_params(params: dict, synth) -> dict:
    """name -> float (scalar parameters) or list (vectors), as params.json stores them."""
    vector = {spec.name: spec.is_vector for spec in synth.params}
    out = {}
    for name, value in params.items():
        flat = np.asarray(value, dtype=np.float64).reshape(-1)
        out[name] = [float(v) for v in flat] if vector.get(name, flat.size > 1) else float(flat[0])
    return out


__all__ = ["AudioFitInterrupted", "AudioFitResult", "fit", "target_of"]
