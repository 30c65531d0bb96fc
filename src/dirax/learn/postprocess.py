"""`dirax learn postprocess`: learn a post-processing filter jointly with denoising (§6.5.3).

Sits on `dirax.learn.task` and `learn.filters`. Inputs: the trace of the program at 1 sample
per pixel (with `keep_iterations`, of its perforated version: the chapter's "Simp Sharpen");
targets: the filter applied to the supersampled reference (spec §8.3), rendered past the tile
by the filter's reach so that the tile's target is what filtering the whole image gives. The
"input" entry of the summary scores the unfiltered 1-SPP colour against the filtered target.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from dirax.learn import task as shared
from dirax.learn.filters import get_filter
from dirax.learn.simplify import simplified_program
from dirax.learn.task import TaskConfig


@dataclass(frozen=True)
class PostprocessConfig(TaskConfig):
    filter: str = "blur"
    keep_iterations: int | None = None  # the input from the perforated program

    def check(self) -> None:
        super().check()
        get_filter(self.filter)


def postprocess_task(program, config: PostprocessConfig, out: Path) -> shared.Task:
    """Inputs: the trace of `program` (perforated, with keep_iterations); targets: the
    filter of `program` supersampled."""
    chosen = get_filter(config.filter)
    source = program
    if config.keep_iterations is not None:
        source = simplified_program(program, config.keep_iterations)
    layout, traced = shared.input_layout(source, "trace", config.target)
    details: dict[str, object] = {"filter": chosen.name, "filter_description": chosen.description}
    if config.keep_iterations is not None:
        details = {**details, "keep_iterations": config.keep_iterations}
    return shared.Task(
        "postprocess", program, layout, traced, details, chosen, target_margin=chosen.margin
    )


def learn_postprocess(program, out, config: PostprocessConfig, progress=None) -> dict:
    """Train, evaluate and write summary.json, compare.png, curves.png into `out`."""
    config.check()
    out = Path(out)
    return shared.learn(postprocess_task(program, config, out), out, config, progress)
