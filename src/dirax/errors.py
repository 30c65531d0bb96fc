"""Exception classes for everything a user can get wrong, and the one place that formats them.

A leaf module: it imports nothing from dirax, so every layer (ir included) may raise these.
Messages say what is wrong, where (the user's file and line when known) and what to do instead.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from types import FrameType


class DiraxError(Exception):
    """Base of every error dirax raises on purpose; the CLI prints it without a traceback."""


class TraceError(DiraxError):
    """The Python function could not be traced into a program (e.g. `if` on a traced value)."""


class ParamError(DiraxError):
    """A parameter name, shape or value does not fit the program's declaration."""


class IRVerificationError(DiraxError):
    """A graph is malformed. This is a bug in a dirax pass, not in user code."""


class UnsupportedOpError(DiraxError):
    """A backend cannot lower some ops of a graph; the message lists every one."""


class NonFiniteError(DiraxError):
    """A program produced NaN or Inf (raised with check=True; a warning otherwise)."""


class ProgramLoadError(DiraxError):
    """A shader name or file could not be turned into a program."""


class GlslImportError(ProgramLoadError):
    """A GLSL shader uses constructs `dx.from_glsl` cannot import (each listed with its line)."""


class ImageError(DiraxError):
    """A target image cannot be read or used (not an image, empty, too small)."""


class MemoryLimitError(DiraxError):
    """A request would need more memory than the machine has (or than max_memory allows)."""


class RunInterrupted(DiraxError):
    """A long run (fit, compare, synth fit) stopped on Ctrl-C or SIGTERM after writing what it
    could; the message says what was kept. The CLI prints it as one line on stderr and exits
    130 (143 for SIGTERM), for every such command in one place (`cli/main.py`)."""


class FitError(DiraxError):
    """A fit cannot start or resume (bad settings, a corrupt or mismatched checkpoint)."""


class AudioError(DiraxError):
    """A sound cannot be read or used (not audio, silent, too short) or a synth fit cannot run."""


class OutputError(DiraxError):
    """An output folder or file cannot be used: a file in the way, read-only, a full disk,
    or another run's files that would be overwritten."""


class GradientError(DiraxError):
    """A gradient was asked for in a way that cannot work (unknown method, bad step, ...)."""


class SmoothingError(DiraxError):
    """A smoothing request cannot work (σ <= 0, an unknown rule, rules for missing nodes)."""


class LearnError(DiraxError):
    """A learning run cannot start or resume (bad settings, a checkpoint from another program
    or another trace layout)."""


def warn_user(message: str, category: type[Warning]) -> None:
    """Warn, attributing the warning to the first stack frame outside the dirax package."""
    import os
    import sys
    import warnings

    package = os.path.dirname(os.path.abspath(__file__)) + os.sep
    frame: FrameType | None = sys._getframe(1)
    level = 1
    while frame is not None and os.path.abspath(frame.f_code.co_filename).startswith(package):
        frame, level = frame.f_back, level + 1
    warnings.warn(message, category, stacklevel=level)


def check_seed(seed) -> int:
    """Seeds are integers in [0, 2**32): raise a DiraxError naming the bad value otherwise."""
    import numbers

    if (
        isinstance(seed, bool)
        or not isinstance(seed, numbers.Integral)
        or not 0 <= int(seed) < 2**32
    ):
        raise DiraxError(f"a seed is an integer from 0 to 2**32 - 1, got {seed!r}")
    return int(seed)
