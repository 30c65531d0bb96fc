"""`dirax learn denoise`: the trace model against RGB and RGBx at equal weights (§6.5.1).

Sits on top of `dirax.learn.task`, the loop every image application shares:
`learn_denoise(program, out, config)` makes the task whose inputs are `dx.trace(program)` (or
the program's own colour with `features="program"`) at 1 sample per pixel and whose targets
are the same program supersampled, trains the three models side by side on the same 1-SPP
batches, validates every `eval_every` steps, checkpoints, and at the end scores the
best-validation models on the test tiles and writes the report. Widths: the trace model
K = 48; each baseline K matched to its weight count by §3.2's formula. Where a program has no
auxiliary features RGBx is RGB (spec §12 B1: "for plane-based Mandelbrot, RGBx = RGB") and is
not trained twice: its entry says `"same_as": "rgb"`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from dirax.errors import LearnError
from dirax.learn import oidn
from dirax.learn import task as shared
from dirax.learn.layout import FeatureLayout
from dirax.learn.network import MARGIN
from dirax.learn.task import TaskConfig

WHITENING_FILE = shared.WHITENING_FILE


@dataclass(frozen=True)
class DenoiseConfig(TaskConfig):
    features: str = "trace"  # or "program": the program's own colour only (a check)

    def check(self) -> None:
        super().check()
        if self.features not in ("trace", "program"):
            raise LearnError(f"features must be 'trace' or 'program', got {self.features!r}")


def _layout(program, config: DenoiseConfig, out: Path) -> FeatureLayout:
    return shared.input_layout(program, config.features, config.target)[0]


def denoise_task(program, layout: FeatureLayout, traced=None) -> shared.Task:
    """Inputs: the features of `program` at 1 SPP; targets: `program` supersampled."""
    return shared.Task("denoise", program, layout, traced)


def _expected(program, layout: FeatureLayout, config: DenoiseConfig) -> dict:
    """What a checkpoint must have been trained on to be resumed by this run."""
    return shared.expected(denoise_task(program, layout), config)


def make_task(program, config: DenoiseConfig, out: Path) -> shared.Task:
    """The denoising task of `program` under `config` (its whitening loaded on resume)."""
    layout, traced = shared.input_layout(program, config.features, config.target)
    return denoise_task(program, layout, traced)


def learn_denoise(program, out, config: DenoiseConfig, progress=None) -> dict:
    """Train, evaluate and write summary.json, compare.png, curves.png into `out`."""
    out = Path(out)
    config.check()
    session = shared.start(make_task(program, config, out), out, config)
    shared.train(session, progress)
    # the pretrained production denoiser on the same inputs (RGB; RGB + albedo + normal)
    summary, panels = shared.evaluate(
        session, lambda raw, reference: oidn.entries(session.layout, raw, reference, MARGIN)
    )
    # the summary's entries, one per model and "input"; "run" says what was learnt
    summary["run"] = shared.run_entry(session)
    shared.write_report(session, summary, panels)
    return summary
