"""Ctrl-C and SIGTERM during a fit: which phases may end at once, which must finish first.

Part of the fit application: `optimize.session` marks its phases here, and the command line
(`dirax.cli.main`) decides what a signal does with them. A phase marked `abandonable` has
nothing to lose: the batched step is compiling, or the results are being computed after the
loop's checkpoint was written. There the CLI prints one line and ends the process at once,
even while XLA compiles in native code, where a KeyboardInterrupt would wait for the compile
(30-80 s) or surface inside JAX, print a traceback and sometimes crash the interpreter on its
way out. A write is wrapped in `held`: a signal arriving meanwhile waits until the file is
complete and is then delivered to whoever handled signals before, so nothing half-written
is left. Without the CLI (a `dx.fit` in a notebook) `abandonable` changes nothing: Ctrl-C
raises KeyboardInterrupt as usual. `StopOnSignal` is the loop's part, shared by the image and
the synth fit: during the iterations a signal asks for a stop after the current one.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

# the signals a fit treats as "stop": Ctrl-C and the polite kill of a supervisor
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)

_notes: list[str] = []  # innermost last: what a stop during the phase leaves behind
_holds = [0]  # writes in progress (nested `held`)


@contextmanager
def abandonable(note: str) -> Iterator[None]:
    """Mark a phase that may end at once; `note` says what a stop now leaves, e.g.
    "compiling the fit's step; nothing was written"."""
    _notes.append(note)
    try:
        yield
    finally:
        _notes.pop()


def abandon_note() -> str | None:
    """The note of the phase running now when it may end at once, else None."""
    if _holds[0] or not _notes:
        return None
    return _notes[-1]


@contextmanager
def held() -> Iterator[None]:
    """Hold SIGINT/SIGTERM while the block runs (a file being written); a signal that came
    meanwhile is raised again afterwards, to the handler that was there before."""
    main = threading.current_thread() is threading.main_thread()
    caught: list[int] = []
    saved = {}
    if main:
        for sig in STOP_SIGNALS:
            saved[sig] = signal.signal(sig, lambda signum, frame: caught.append(signum))
    _holds[0] += 1
    try:
        yield
    finally:
        _holds[0] -= 1
        for sig, handler in saved.items():
            signal.signal(sig, handler)
        for signum in dict.fromkeys(caught):  # each signal once, in order of arrival
            signal.raise_signal(signum)


__all__ = ["STOP_SIGNALS", "abandon_note", "abandonable", "held"]


class StopOnSignal:
    """While active, SIGINT (Ctrl-C) and SIGTERM ask the loop to stop after the current
    iteration instead of killing it mid-update; a second Ctrl-C interrupts at once."""

    def __init__(self):
        self.flag = False
        self._saved = {}

    def requested(self) -> bool:
        return self.flag

    def _handle(self, signum, frame):
        if self.flag and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.flag = True

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for sig in STOP_SIGNALS:
                self._saved[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc):
        for sig, handler in self._saved.items():
            signal.signal(sig, handler)
