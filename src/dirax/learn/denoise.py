"""`dirax learn denoise`: the trace model against RGB and RGBx at equal weights (§6.5.1).

Sits on top of `dirax.learn`: `learn_denoise(program, out, config)` builds the feature layout
(`dx.trace(program)`, or the program's own colour with `features="program"`), fits the
whitening on training renders, makes the splits (`data.TileSource`), trains the three models
side by side on the same 1-SPP batches (`train`), validates every `eval_every` steps,
checkpoints, and at the end scores the best-validation models on the test tiles and writes
the report (`report`). Widths: the trace model K = 48; each baseline K matched to its weight
count by §3.2's formula. Where a program has no auxiliary features RGBx is RGB (spec §12 B1:
"for plane-based Mandelbrot, RGBx = RGB") and is not trained twice: its entry says
`"same_as": "rgb"`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from dirax.errors import LearnError
from dirax.learn import checkpoint, oidn, report
from dirax.learn.data import Split, TileSource
from dirax.learn.layout import FeatureLayout, program_layout, trace_layout
from dirax.learn.metrics import LPIPS_UNAVAILABLE, scores
from dirax.learn.network import MARGIN, WIDTH, matched_width, weight_count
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
class DenoiseConfig:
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
    features: str = "trace"  # or "program": the program's own colour only (a check)
    target: int | None = 200
    resume: bool = False

    def check(self) -> None:
        for name in (
            "steps",
            "size",
            "batch",
            "spp",
            "train_tiles",
            "val_tiles",
            "test_tiles",
            "width",
        ):
            if getattr(self, name) < 1:
                flag = "--" + name.replace("_", "-")
                raise LearnError(f"{flag} must be at least 1, got {getattr(self, name)}")
        if self.eval_every < 1:
            raise LearnError(f"--eval-every must be at least 1, got {self.eval_every}")
        if self.features not in ("trace", "program"):
            raise LearnError(f"features must be 'trace' or 'program', got {self.features!r}")


@dataclass
class Session:
    """Everything one run holds: the data, the layout, the models."""

    program: object
    layout: FeatureLayout
    source: TileSource
    splits: dict[str, Split]
    runs: dict[str, ModelRun]
    config: DenoiseConfig
    out: Path
    step: int = 0


def _layout(program, config: DenoiseConfig, out: Path) -> FeatureLayout:
    if config.features == "program":
        return program_layout(program)
    layout, traced = trace_layout(program, config.target)
    path = out / WHITENING_FILE
    if config.resume and path.is_file():
        layout.whitening = traced.load_whitening(path)
    return layout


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


def _widths(layout: FeatureLayout, width: int = WIDTH) -> dict[str, tuple[int, int]]:
    """(inputs, K) per model: K = width (48) for the trace model, baselines matched to it."""
    n_trace = layout.inputs("trace")
    out = {"trace": (n_trace, width)}
    for name in ("rgb", "rgbx"):
        n = layout.inputs(name)
        out[name] = (n, matched_width(n_trace, n, width))
    return out


def start(program, out: Path, config: DenoiseConfig) -> Session:
    """The run's session; `out` is checked by the caller (`dirax.cli.learn` claims it with
    `rundir.claim`: no earlier run there unless --resume or --force)."""
    config.check()
    out.mkdir(parents=True, exist_ok=True)  # (a --force run's old files go at its first write)
    layout = _layout(program, config, out)
    expected = _expected(program, layout, config)
    loaded = checkpoint.load(out, expected) if config.resume else None  # refused before work
    source = TileSource(program, layout, config.size, config.spp, config.seed)
    widths = _widths(layout, config.width)
    names = ["trace", "rgb"] + (["rgbx"] if layout.aux else [])
    runs = {
        n: new_run(n, *widths[n], config.seed, config.learning_rate, config.width) for n in names
    }
    session = Session(program, layout, source, {}, runs, config, out)
    counts = {"train": config.train_tiles, "val": config.val_tiles, "test": config.test_tiles}
    session.splits = {k: source.split(n, i) for i, (k, n) in enumerate(counts.items())}
    _fit_whitening(session)
    if loaded is not None:
        _restore(session, *loaded)
    return session


def _expected(program, layout: FeatureLayout, config: DenoiseConfig) -> dict:
    """What a checkpoint must have been trained on to be resumed by this run."""
    return {
        "program": program.name,
        "program_fingerprint": checkpoint.program_fingerprint(program),
        "features": layout.kind,
        "layout_fingerprint": layout.fingerprint(),
        "size": config.size,
        "widths": {n: list(r_k) for n, r_k in _widths(layout, config.width).items()},
    }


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
        **_expected(session.program, session.layout, session.config),
        "step": session.step,
        "seed": session.config.seed,
        "models": models,
    }
    checkpoint.save(session.out, meta, arrays)


def _inputs(session: Session, name: str, raw, jitter) -> np.ndarray:
    return session.layout.model_input(name, raw, jitter)


def validate(session: Session, fixed) -> None:
    raw, jitter = fixed
    reference = session.splits["val"].reference
    for name, run in session.runs.items():
        value = scores(predict(run.model, _inputs(session, name, raw, jitter)), reference)["psnr"]
        run.record(session.step, value)


def train(session: Session, progress=None) -> None:
    """Train every model up to config.steps, validating and checkpointing on the way."""
    config, val = session.config, session.source.fixed_inputs(session.splits["val"], 0)
    if session.step == 0 and not any(r.curve for r in session.runs.values()):
        validate(session, val)
    while session.step < config.steps:
        train_split = session.splits["train"]
        raw, jitter, target = session.source.batch(train_split, session.step, config.batch)
        losses = {
            n: train_step(r, _inputs(session, n, raw, jitter), target)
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


def evaluate(session: Session) -> tuple[dict, dict[str, np.ndarray]]:
    """Best-validation models on the test tiles: the summary and tile 0 of each panel."""
    from dirax.learn.network import load_state_arrays

    test = session.splits["test"]
    raw, jitter = session.source.fixed_inputs(test, 1)
    noisy = session.layout.colour(raw)[:, MARGIN:-MARGIN, MARGIN:-MARGIN]  # the output tile
    summary: dict = {"input": scores(noisy, test.reference)}
    panels = {"input": noisy[0], "reference": test.reference[0]}
    for name, run in session.runs.items():
        if run.best:
            load_state_arrays(run.model, run.best)
        estimate = predict(run.model, _inputs(session, name, raw, jitter))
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
    # the pretrained production denoiser on the same inputs (RGB; RGB + albedo + normal)
    summary.update(oidn.entries(session.layout, raw, test.reference, MARGIN))
    return summary, panels


def learn_denoise(program, out, config: DenoiseConfig, progress=None) -> dict:
    """Train, evaluate and write summary.json, compare.png, curves.png into `out`."""
    out = Path(out)
    session = start(program, out, config)
    train(session, progress)
    summary, panels = evaluate(session)
    summary["run"] = {
        "program": program.name,
        "features": session.layout.kind,
        "channels": session.layout.channels,
        "steps": session.step,
        "lpips": f"off: {LPIPS_UNAVAILABLE}",
        "config": asdict(config),
    }
    report.write_summary(out, summary)
    report.write_compare(out, panels)
    curves = {name: run.curve for name, run in session.runs.items()}
    report.write_curves(out, curves, summary["input"]["psnr"])
    return summary
