"""The training task every image application of `dirax learn` shares (ch. 6 §6.5.1-§6.5.3).

Sits on `data`, `train`, `checkpoint` and `report`; the applications (`denoise`, `simplify`,
`postprocess`) only say what their `Task` is:

- the inputs: a `FeatureLayout` of one program (the trace of the full program, of a
  simplified one, or that program's own colour), drawn at 1 sample per pixel;
- the target: the colour of `program` (the full shader) supersampled, optionally put through
  an image filter (`learn.filters`) that reads `target_margin` pixels past the tile;
- the models, each reading some of the channels (`ModelSpec`): by default the trace model
  (every channel, K = 48) and the RGB and RGBx baselines at matched weight counts (§3.2).

The loop is one for all: `start` (fit or load the whitening, make the splits, refuse a
checkpoint of another program, layout or application), `train` (every model on the same
batches, validating every `eval_every` steps, checkpointing), `evaluate` (the best-validation
models on the test tiles), `run_entry` and `write_report` (summary.json, compare.png,
curves.png). Where a layout has no auxiliary features RGBx is RGB and is not trained twice:
its entry says `"same_as": "rgb"`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dirax.errors import LearnError
from dirax.learn import checkpoint, report
from dirax.learn.data import Split, TileSource
from dirax.learn.layout import (
    OFFSET_CHANNELS,
    FeatureLayout,
    program_layout,
    trace_layout,
)
from dirax.learn.metrics import LPIPS_UNAVAILABLE, scores
from dirax.learn.network import MARGIN, WIDTH, matched_width, weight_count
from dirax.learn.sampling import Camera, renderer
from dirax.learn.train import (
    LEARNING_RATE,
    ModelRun,
    new_run,
    optimizer_arrays,
    predict,
    restore,
    train_step,
)
from dirax.optimize import rundir

WHITENING_TILES = 8
WHITENING_FILE = "whitening.npz"


@dataclass(frozen=True)
class TaskConfig:
    """The loop's settings, the same for every application."""

    steps: int = 400
    size: int = 64
    seed: int = 0
    batch: int = 4
    spp: int = 64
    train_tiles: int = 64
    val_tiles: int = 8
    test_tiles: int = 4
    eval_every: int = 50
    learning_rate: float = LEARNING_RATE
    width: int = WIDTH  # the trunk's channels; the spec allows 24 "to save time" (§12 B1)
    target: int | None = 200
    resume: bool = False

    def check(self) -> None:
        counts = ("steps", "size", "batch", "spp", "train_tiles", "val_tiles", "test_tiles")
        for name in (*counts, "width"):
            if getattr(self, name) < 1:
                flag = "--" + name.replace("_", "-")
                raise LearnError(f"{flag} must be at least 1, got {getattr(self, name)}")
        if self.eval_every < 1:
            raise LearnError(f"--eval-every must be at least 1, got {self.eval_every}")


@dataclass(frozen=True)
class ModelSpec:
    """One model: the feature channels it reads (model-ready: `FeatureLayout.whitened`) and
    its first-layer width K."""

    channels: tuple[int, ...]
    k: int


@dataclass
class Task:
    """What one application learns: inputs from `layout`, targets from `program`."""

    application: str  # "denoise", "simplify", "postprocess": a checkpoint says which
    program: Any  # the target's program: its parameters are the cameras, its colour the GT
    layout: FeatureLayout
    traced: Any = None  # the TracedProgram of a trace layout (loads its whitening)
    details: dict = field(default_factory=dict)  # settings a resumed run must share
    target: Callable[[np.ndarray], np.ndarray] | None = None  # (B, H, W, 3) -> same: a filter
    target_margin: int = 0  # pixels `target` reads past the tile on each side
    models: dict[str, ModelSpec] = field(default_factory=dict)  # {}: `default_models`


def input_layout(program, features: str, target: int | None):
    """(layout, traced): `program`'s colour ("program") or `dx.trace(program, target)`
    ("trace"; traced is its TracedProgram, whose whitening `start` fits or, resuming, loads)."""
    if features == "program":
        return program_layout(program), None
    return trace_layout(program, target)


def _default_widths(layout: FeatureLayout, width: int) -> dict[str, tuple[int, int]]:
    """(inputs, K) of the trace model (K = width) and of each baseline, K matched to it."""
    n_trace = layout.inputs("trace")
    out = {"trace": (n_trace, width)}
    for name in ("rgb", "rgbx"):
        n = layout.inputs(name)
        out[name] = (n, matched_width(n_trace, n, width))
    return out


def default_models(layout: FeatureLayout, width: int) -> dict[str, ModelSpec]:
    """The trace model on every trace channel and the RGB (and RGBx, where the layout has
    auxiliary features) baselines."""
    names = ["trace", "rgb"] + (["rgbx"] if layout.aux else [])
    k = _default_widths(layout, width)
    return {n: ModelSpec(layout.model_channels(n), k[n][1]) for n in names}


def models_of(task: Task, width: int) -> dict[str, ModelSpec]:
    return task.models or default_models(task.layout, width)


def widths(task: Task, width: int) -> dict[str, list[int]]:
    """[inputs, K] per model, as a checkpoint records them (the default models' RGBx entry
    is there even when RGBx is RGB and not trained)."""
    if task.models:
        return {n: [len(m.channels) + OFFSET_CHANNELS, m.k] for n, m in task.models.items()}
    return {n: list(r_k) for n, r_k in _default_widths(task.layout, width).items()}


class TaskSource(TileSource):
    """The tiles of a task: references are the task's target of the supersampled colour."""

    def __init__(self, task: Task, size: int, spp: int, seed: int):
        super().__init__(task.program, task.layout, size, spp, seed)
        self.task = task

    def reference(self, cameras: list[Camera], rng: np.random.Generator) -> np.ndarray:
        """filter(reference over the tile and `target_margin` more), cut to the tile."""
        task, m = self.task, self.task.target_margin
        if task.target is None:
            return super().reference(cameras, rng)
        wide = renderer(self.program.graph, self.size + 2 * m, self.size + 2 * m)
        moved = [Camera(c.params, (c.origin[0] - m, c.origin[1] - m)) for c in cameras]
        colour = np.clip(wide.supersampled(moved, self.spp, rng)[..., :3], 0.0, 1.0)
        filtered = np.asarray(task.target(colour), np.float32)
        return np.clip(filtered[:, m : filtered.shape[1] - m, m : filtered.shape[2] - m], 0, 1)


@dataclass
class Session:
    """Everything one run holds: the task, the data, the models."""

    task: Task
    source: TileSource
    splits: dict[str, Split]
    runs: dict[str, ModelRun]
    config: TaskConfig
    out: Path
    step: int = 0

    @property
    def layout(self) -> FeatureLayout:
        return self.task.layout


def _fit_whitening(session: Session) -> None:
    """§6.3.3 statistics from raw 1-SPP renders of training tiles, saved next to the model."""
    if session.layout.kind != "trace" or hasattr(session.layout.whitening, "fingerprint"):
        return
    from dirax.learn.whiten import fit_whitening

    split = session.splits["train"]
    raw, _ = session.source.feature_tiles(split.cameras[:WHITENING_TILES], session.source.rng(99))
    whitening = fit_whitening([session.layout.features(raw)], session.layout.fingerprint())
    rundir.atomic_write(session.out / WHITENING_FILE, whitening.save)
    session.layout.whitening = whitening


def expected(task: Task, config) -> dict:
    """What a checkpoint must have been trained on to be resumed by this run."""
    return {
        "application": task.application,
        "task": task.details,
        "program": task.program.name,
        "program_fingerprint": checkpoint.program_fingerprint(task.program),
        "features": task.layout.kind,
        "layout_fingerprint": task.layout.fingerprint(),
        "size": config.size,
        "widths": widths(task, config.width),
    }


def start(task: Task, out: Path, config) -> Session:
    """The run's session; `out` is checked by the caller (`dirax.cli.learn` claims it with
    `rundir.claim`: no earlier run there unless --resume or --force)."""
    config.check()
    out.mkdir(parents=True, exist_ok=True)  # (a --force run's old files go at its first write)
    loaded = checkpoint.load(out, expected(task, config)) if config.resume else None
    whitening = out / WHITENING_FILE
    if loaded is not None and task.traced is not None and whitening.is_file():
        task.layout.whitening = task.traced.load_whitening(whitening)
    source = TaskSource(task, config.size, config.spp, config.seed)
    models = models_of(task, config.width)
    n_in = {name: len(m.channels) + OFFSET_CHANNELS for name, m in models.items()}
    runs = {
        name: new_run(name, n_in[name], m.k, config.seed, config.learning_rate, config.width)
        for name, m in models.items()
    }
    session = Session(task, source, {}, runs, config, out)
    counts = {"train": config.train_tiles, "val": config.val_tiles, "test": config.test_tiles}
    session.splits = {k: source.split(n, i) for i, (k, n) in enumerate(counts.items())}
    _fit_whitening(session)
    if loaded is not None:
        _restore(session, *loaded)
    return session


def _restore(session: Session, meta: dict, arrays: dict) -> None:
    for name, run in session.runs.items():
        part = {
            prefix: {
                key.split("/", 2)[2]: value
                for key, value in arrays.items()
                if key.startswith(f"{prefix}/{name}/")
            }
            for prefix in ("params", "best", "opt")
        }
        restore(run, part["params"], part["best"], part["opt"])
        info = meta["models"][name]
        run.curve = [tuple(c) for c in info["curve"]]
        run.best_psnr, run.best_step = info["best_psnr"], info["best_step"]
    session.step = int(meta["step"])


def save(session: Session) -> None:
    from dirax.learn.network import state_arrays

    arrays: dict[str, np.ndarray] = {}
    models = {}
    for name, run in session.runs.items():
        parts = (
            ("params", state_arrays(run.model)),
            ("best", run.best),
            ("opt", optimizer_arrays(run)),
        )
        for prefix, values in parts:
            arrays.update({f"{prefix}/{name}/{k}": v for k, v in values.items()})
        models[name] = {"curve": run.curve, "best_psnr": run.best_psnr, "best_step": run.best_step}
    meta = {
        **expected(session.task, session.config),
        "step": session.step,
        "seed": session.config.seed,
        "models": models,
    }
    checkpoint.save(session.out, meta, arrays)


def model_input(session: Session, name: str, raw, jitter) -> np.ndarray:
    """(B, H, W, n) input of model `name`: its channels, model-ready (the trace whitened,
    colour and auxiliary features mapped to [-1, 1]), and the two sub-pixel offsets."""
    spec = models_of(session.task, session.config.width)[name]
    picked = session.layout.whitened(raw)[..., list(spec.channels)]
    return np.concatenate([picked, jitter.astype(np.float32)], axis=-1)


def validate(session: Session, fixed) -> None:
    raw, jitter = fixed
    reference = session.splits["val"].reference
    for name, run in session.runs.items():
        estimate = predict(run.model, model_input(session, name, raw, jitter))
        run.record(session.step, scores(estimate, reference)["psnr"])


def train(session: Session, progress=None) -> None:
    """Train every model up to config.steps, validating and checkpointing on the way."""
    config, val = session.config, session.source.fixed_inputs(session.splits["val"], 0)
    if session.step == 0 and not any(r.curve for r in session.runs.values()):
        validate(session, val)
    while session.step < config.steps:
        train_split = session.splits["train"]
        raw, jitter, target = session.source.batch(train_split, session.step, config.batch)
        losses = {
            n: train_step(r, model_input(session, n, raw, jitter), target)
            for n, r in session.runs.items()
        }
        session.step += 1
        if session.step % config.eval_every == 0 or session.step == config.steps:
            validate(session, val)
            save(session)
        if progress is not None:
            progress(session.step, losses)
    if not (session.out / checkpoint.CHECKPOINT).exists():
        save(session)


def best_models(session: Session) -> None:
    """Every model set to its best-validation parameters (model selection, §6.4.5)."""
    from dirax.learn.network import load_state_arrays

    for run in session.runs.values():
        if run.best:
            load_state_arrays(run.model, run.best)


def evaluate(session: Session, extra=None) -> tuple[dict, dict[str, np.ndarray]]:
    """Best-validation models on the test tiles: the summary and tile 0 of each panel;
    `extra(raw, reference)` adds entries of its own (denoise: the OIDN peer)."""
    test = session.splits["test"]
    raw, jitter = session.source.fixed_inputs(test, 1)
    noisy = session.layout.colour(raw)[:, MARGIN:-MARGIN, MARGIN:-MARGIN]  # the output tile
    summary: dict = {"input": scores(noisy, test.reference)}
    panels = {"input": noisy[0], "reference": test.reference[0]}
    best_models(session)
    for name, run in session.runs.items():
        estimate = predict(run.model, model_input(session, name, raw, jitter))
        summary[name] = {
            **scores(estimate, test.reference),
            "weights": weight_count(run.model),
            "inputs": run.n_in,
            "k": run.k,
            "best_step": run.best_step,
        }
        panels[name] = estimate[0]
    if "rgbx" not in session.runs:
        summary["rgbx"] = {**summary["rgb"], "same_as": "rgb", "aux": []}
        panels["rgbx"] = panels["rgb"]
    if extra is not None:
        summary.update(extra(raw, test.reference))
    return summary, panels


def run_entry(session: Session) -> dict:
    """The summary's "run" entry: what was learnt from what, and the settings."""
    task = session.task
    entry = {
        "program": task.program.name,
        "features": session.layout.kind,
        "channels": session.layout.channels,
        "steps": session.step,
        "lpips": f"off: {LPIPS_UNAVAILABLE}",
        "config": asdict(session.config),
    }
    if task.application != "denoise":
        entry = {"application": task.application, **entry, **task.details}
    return entry


def write_report(session: Session, summary: dict, panels: dict[str, np.ndarray]) -> None:
    """summary.json, compare.png and curves.png into the run's folder."""
    report.write_summary(session.out, summary)
    report.write_compare(session.out, panels)
    curves = {name: run.curve for name, run in session.runs.items()}
    report.write_curves(session.out, curves, summary["input"]["psnr"])


def learn(task: Task, out, config, progress=None) -> dict:
    """Train, evaluate and write summary.json, compare.png, curves.png into `out`."""
    session = start(task, Path(out), config)
    train(session, progress)
    summary, panels = evaluate(session)
    summary["run"] = run_entry(session)
    write_report(session, summary, panels)
    return summary
