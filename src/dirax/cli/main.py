"""The `dirax` command line: the parser of every command, and errors turned into exit codes.

Sits on top of everything. Each command lives in its own module of `dirax.cli` with an
`add_parser(subparsers)` that registers it and a `cmd_*` function that runs it; this module
imports them all (none imports this one, nor each other) and runs the one named. Every error
dirax raises on purpose (`DiraxError`), and failures to write the output, are printed as
`dirax: error: ...` with exit status 2; warnings (NaN/Inf, out-of-range parameters) as
`dirax: warning: ...`.

Ctrl-C (SIGINT) and SIGTERM end every command with one line on stderr and exit status 130
(SIGINT) or 143 (SIGTERM), 128 plus the signal number as a shell reports it, never with a
traceback. A command that keeps something on a stop (the fit loop writes a checkpoint,
`compare` the methods it finished) gets a KeyboardInterrupt as usual (SIGTERM raises
`Terminated`, a KeyboardInterrupt). `dirax fit` ends at once in the phases that
`dirax.optimize.interrupts` marks abandonable (the step compiling, the results computed after
the checkpoint), even inside XLA's native compile: a watcher thread, woken by the signal
through `signal.set_wakeup_fd`, prints the line and leaves by `os._exit`, so no exception is
raised inside JAX and no XLA thread is torn down by the interpreter's exit.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import warnings

from dirax import NonFiniteWarning, ParamRangeWarning
from dirax.cli import (
    compare,
    export,
    fit,
    grad_map,
    info,
    learn,
    learn_boids,
    listing,
    render,
    sequence,
    smooth,
    synth,
    synth_compare,
    trace,
    view,
)
from dirax.cli.args import EXIT_ERROR, EXIT_INTERRUPTED, EXIT_OK, attach_dash_values
from dirax.errors import DiraxError, RunInterrupted
from dirax.optimize import interrupts

# in the order `dirax --help` lists them
COMMANDS = (
    listing,
    info,
    render,
    grad_map,
    fit,
    compare,
    export,
    view,
    sequence,
    smooth,
    trace,
    synth,
    synth_compare,
    learn,
)

# commands that may end at once inside an abandonable phase: `fit` alone. compare and
# fit-sequence run fits too, but keep what they finished when stopped (KeyboardInterrupt)
EXIT_AT_ONCE = frozenset({"fit"})
SIGNAL_NAMES: dict[int, str] = {signal.SIGINT: "Ctrl-C (SIGINT)", signal.SIGTERM: "SIGTERM"}


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C so that every `except KeyboardInterrupt` saves its work."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dirax",
        description="dirax: render, inspect and list discontinuous programs such as shaders.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for command in COMMANDS:
        if command is learn:  # `learn boids` lives in a module of its own
            learn.add_parser(sub, applications=(learn_boids.add_parser,))
        else:
            command.add_parser(sub)
    return parser


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """warnings.showwarning for the CLI: one `dirax: warning:` line on stderr."""
    ours = issubclass(category, NonFiniteWarning | ParamRangeWarning)
    kind = "" if ours else f"{category.__name__}: "
    print(f"dirax: warning: {kind}{message}", file=sys.stderr)


def _exit_status(done: SystemExit) -> int:
    """argparse's SystemExit (--help, or a usage error it already printed) as a status."""
    if isinstance(done.code, int):
        return done.code
    return EXIT_OK if done.code is None else EXIT_ERROR


class _Signals:
    """SIGINT/SIGTERM while a command runs: a KeyboardInterrupt in the main thread, or, in an
    abandonable phase of a command of EXIT_AT_ONCE, one line and `os._exit` at once."""

    def __init__(self, exit_at_once: bool):
        self.exit_at_once = exit_at_once
        self.received: int | None = None  # the last stop signal, whoever handled it
        self._lock = threading.Lock()
        self._saved: dict = {}
        self._pipe: tuple[int, int] | None = None

    def __enter__(self):
        if threading.current_thread() is not threading.main_thread():
            return self  # signal handlers belong to the main thread; leave them alone
        for sig in interrupts.STOP_SIGNALS:
            self._saved[sig] = signal.signal(sig, self._handle)
        # the watcher also records the signals that the fit loop's own handler takes
        read, write = os.pipe()
        os.set_blocking(write, False)
        self._previous_fd = signal.set_wakeup_fd(write, warn_on_full_buffer=False)
        self._pipe = (read, write)
        self._watcher = threading.Thread(target=self._watch, name="dirax-signals", daemon=True)
        self._watcher.start()
        return self

    def __exit__(self, *exc):
        for sig, handler in self._saved.items():
            signal.signal(sig, handler)
        if self._pipe is not None:
            signal.set_wakeup_fd(self._previous_fd)
            os.close(self._pipe[1])  # the watcher reads end-of-file and returns
            self._watcher.join()
            os.close(self._pipe[0])

    def status(self, default: int = EXIT_INTERRUPTED) -> int:
        """128 + the signal's number (130 SIGINT, 143 SIGTERM), `default` before any."""
        return 128 + self.received if self.received is not None else default

    def _handle(self, signum, frame):
        """The main thread's handler: end at once when abandonable, else raise."""
        self.received = signum
        note = interrupts.abandon_note() if self.exit_at_once else None
        if note is not None:
            self._exit_now(signum, note)
        raise Terminated if signum == signal.SIGTERM else KeyboardInterrupt

    def _watch(self) -> None:
        """The watcher thread: each byte is a signal's number (`set_wakeup_fd`). It acts only
        when our handler is the one installed (not the fit loop's, nor a write's hold)."""
        assert self._pipe is not None
        while data := os.read(self._pipe[0], 64):
            for signum in data:
                if signum not in SIGNAL_NAMES:
                    continue
                self.received = signum
                note = interrupts.abandon_note() if self.exit_at_once else None
                if note is not None and signal.getsignal(signum) == self._handle:
                    self._exit_now(signum, note)

    def _exit_now(self, signum: int, note: str) -> None:
        with self._lock:  # the watcher and the main thread may both get here
            _flush_stdout()
            line = f"dirax: interrupted by {SIGNAL_NAMES[signum]} while {note}\n"
            os.write(sys.stderr.fileno(), line.encode())
            os._exit(128 + signum)


def _flush_stdout() -> None:
    """Flush stdout from any thread, giving up after a second (its lock may be held)."""
    flusher = threading.Thread(target=lambda: sys.stdout.flush(), daemon=True)
    flusher.start()
    flusher.join(timeout=1.0)


def main(argv: list[str] | None = None) -> int:
    """Run the dirax command line; returns the exit status (0 ok, 2 error, 130/143 stopped
    by SIGINT/SIGTERM)."""
    parser = build_parser()
    try:
        args = parser.parse_args(attach_dash_values(sys.argv[1:] if argv is None else argv))
    except SystemExit as done:
        return _exit_status(done)
    with warnings.catch_warnings(), _Signals(args.command in EXIT_AT_ONCE) as signals:
        for category in (NonFiniteWarning, ParamRangeWarning):  # every one, not once per line
            warnings.filterwarnings("always", category=category)
        warnings.showwarning = _show_warning
        try:
            status = args.run(args, sys.stdout)
        except RunInterrupted as stop:  # what was kept, and how to go on: one line
            print(f"dirax: {stop}", file=sys.stderr)
            return signals.status()
        except (DiraxError, OSError) as error:
            print(f"dirax: error: {error}", file=sys.stderr)
        except KeyboardInterrupt:
            name = SIGNAL_NAMES[signals.received or signal.SIGINT]
            print(f"dirax: interrupted by {name}", file=sys.stderr)
            return signals.status()
        else:
            # a command that stopped on its own after a signal (the fit loop's checkpoint)
            return signals.status() if status == EXIT_INTERRUPTED else status
    return EXIT_ERROR


if __name__ == "__main__":
    sys.exit(main())
