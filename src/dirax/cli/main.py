"""The `dirax` command line: the parser of every command, and errors turned into exit codes.

Sits on top of everything. Each command lives in its own module of `dirax.cli` with an
`add_parser(subparsers)` that registers it and a `cmd_*` function that runs it; this module
imports them all (none imports this one, nor each other) and runs the one named. Every error
dirax raises on purpose (`DiraxError`), and failures to write the output, are printed as
`dirax: error: ...` with exit status 2; warnings (NaN/Inf, out-of-range parameters) as
`dirax: warning: ...`.
"""

from __future__ import annotations

import argparse
import sys
import warnings

from dirax import NonFiniteWarning, ParamRangeWarning
from dirax.cli import (
    compare,
    export,
    fit,
    grad_map,
    info,
    learn,
    listing,
    render,
    sequence,
    smooth,
    trace,
    view,
)
from dirax.cli.args import EXIT_ERROR, EXIT_OK
from dirax.errors import DiraxError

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
    learn,
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dirax",
        description="dirax: render, inspect and list discontinuous programs such as shaders.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for command in COMMANDS:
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


def main(argv: list[str] | None = None) -> int:
    """Run the dirax command line; returns the exit status (0 ok, 2 error)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as done:
        return _exit_status(done)
    with warnings.catch_warnings():
        for category in (NonFiniteWarning, ParamRangeWarning):  # every one, not once per line
            warnings.filterwarnings("always", category=category)
        warnings.showwarning = _show_warning
        try:
            return args.run(args, sys.stdout)
        except DiraxError as error:
            print(f"dirax: error: {error}", file=sys.stderr)
        except OSError as error:
            print(f"dirax: error: {error}", file=sys.stderr)
    return EXIT_ERROR


if __name__ == "__main__":
    sys.exit(main())
