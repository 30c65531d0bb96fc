"""`dirax learn simplify`: reconstruct the full shader from a simplified one (§6.5.2).

Sits on `dirax.learn.task`. The simplified program is the original with every loop perforated
to its first N iterations (`Program.derive(keep_iterations=N)`, `transforms.perforate`; spec
§8.2: the chapter's simplified Mandelbrot runs 10 of the 20 iterations). Inputs: the trace of
the simplified program at 1 sample per pixel (the RGB and RGBx baselines: its colour and
auxiliary features); targets: the original program supersampled, as for denoising. The
"input" entry of the summary scores the simplified program's own 1-SPP colour.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from dirax.errors import LearnError
from dirax.learn import task as shared
from dirax.learn.task import TaskConfig


@dataclass(frozen=True)
class SimplifyConfig(TaskConfig):
    keep_iterations: int = 10

    def check(self) -> None:
        super().check()
        if self.keep_iterations < 1:
            raise LearnError(f"--keep-iterations must be at least 1, got {self.keep_iterations}")


def simplified_program(program, keep_iterations: int):
    """`program` with its loops perforated to `keep_iterations`; its graph is built now, so
    a program with no loop, or a count not below the loop's bound, is refused before work
    (`transforms.perforate.PerforationError`)."""
    simplified = program.derive(keep_iterations=keep_iterations)
    simplified.graph  # noqa: B018 (built for its checks)
    return simplified


def simplify_task(program, config: SimplifyConfig, out: Path) -> shared.Task:
    """Inputs: the trace of the perforated program; targets: `program` supersampled."""
    simplified = simplified_program(program, config.keep_iterations)
    layout, traced = shared.input_layout(simplified, "trace", config.target)
    details = {"keep_iterations": config.keep_iterations, "input_program": simplified.name}
    return shared.Task("simplify", program, layout, traced, details)


def learn_simplify(program, out, config: SimplifyConfig, progress=None) -> dict:
    """Train, evaluate and write summary.json, compare.png, curves.png into `out`."""
    config.check()
    out = Path(out)
    return shared.learn(simplify_task(program, config, out), out, config, progress)
