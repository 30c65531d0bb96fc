"""Pruning after a fit: drop the components that do not change the result (§3.4.1.1).

An application on top of the compiler. Programs mark removable steps with
`dx.eliminate_if_unused`; over-parameterised shaders (ten rings to draw a five-ring logo, to
avoid local minima) converge with some components unused: pushed off-image, or hidden behind
another one. `prune` removes those so the exported program keeps only what shows.

The rule, greedy in trace order: starting from the fitted program, try removing each
component on top of those already removed, and keep it removed when the loss does not grow by
more than the relative `tolerance`,

    loss_new <= loss_current * (1 + tolerance) + 1e-12,

after which loss_current = loss_new. The caller supplies `loss(program, params) -> float`
(typically: render and compare with the target image).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

from tqdm.auto import tqdm

from dirax.errors import DiraxError, NonFiniteError
from dirax.program import Program

ABSOLUTE_SLACK = 1e-12  # lets a zero loss stay zero through float noise
PROGRESS_FROM = 4  # show a progress bar from this many components on


@dataclass(frozen=True)
class PruneResult:
    """The reduced program, the components removed (trace order), and the loss before/after."""

    program: Program
    removed: tuple[str, ...]
    loss_before: float
    loss_after: float


def _evaluate(loss, program: Program, params, what: str) -> float:
    value = float(loss(program, params))
    if not math.isfinite(value):
        raise NonFiniteError(f"the loss is {value} for {what}; prune needs a finite loss")
    return value


def prune(program: Program, params, loss, tolerance: float = 0.0) -> PruneResult:
    """Remove, greedily in trace order, every component whose removal keeps the loss within
    `tolerance` (relative) of the current loss; see the module docstring for the rule.

    `params` are the fitted values (passed unchanged to `loss`); the removed components'
    parameters stay declared, unused. A program without components comes back as it is.
    """
    ok = isinstance(tolerance, numbers.Real) and not isinstance(tolerance, bool)
    if not (ok and math.isfinite(tolerance) and tolerance >= 0):
        raise DiraxError(f"prune's tolerance is a finite number >= 0, got {tolerance!r}")
    current_loss = _evaluate(loss, program, params, f"program {program.name!r}")
    loss_before = current_loss
    candidates = [c for c in program.components if c not in program.removed]
    removed: list[str] = []
    current = program
    bar = tqdm(
        candidates,
        desc=f"prune {program.name}",
        leave=False,
        disable=None if len(candidates) >= PROGRESS_FROM else True,
    )
    for name in bar:
        candidate = current.without([name])
        new_loss = _evaluate(loss, candidate, params, f"{program.name!r} without {name!r}")
        if new_loss <= current_loss * (1 + tolerance) + ABSOLUTE_SLACK:
            current, current_loss = candidate, new_loss
            removed.append(name)
    return PruneResult(current, tuple(removed), loss_before, current_loss)
