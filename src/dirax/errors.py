"""Exception classes for everything a user can get wrong, and the one place that formats them.

A leaf module: it imports nothing from dirax, so every layer (ir included) may raise these.
Messages say what is wrong, where (the user's file and line when known) and what to do instead.
"""

from __future__ import annotations


class DiraxError(Exception):
    """Base class of every error dirax raises on purpose. The CLI prints these without a traceback."""


class TraceError(DiraxError):
    """The Python function could not be traced into a dirax program (e.g. `if` on a traced value)."""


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


class GradientError(DiraxError):
    """A gradient was asked for in a way that cannot work (unknown method, bad step, ...)."""
