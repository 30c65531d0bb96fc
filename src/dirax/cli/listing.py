"""The `dirax list` command: every built-in program with its parameter count and first sentence.

Part of the command line (`dirax.cli.main` registers `add_parser`); the programs are
`dirax.shaders.BUILTINS`.
"""

from __future__ import annotations

from dirax.cli.output import first_line, param_count
from dirax.shaders import BUILTINS


def cmd_list(args, out) -> int:
    width = max(len(name) for name in BUILTINS)
    for name, program in BUILTINS.items():
        print(
            f"{name:<{width}}  {param_count(program):<22}  {first_line(program.__doc__)}",
            file=out,
        )
    return 0


def add_parser(sub) -> None:
    """Register `dirax list` on an argparse subparsers object."""
    p = sub.add_parser(
        "list",
        help="list the built-in programs",
        description="List the built-in programs with a one-line description and parameter counts.",
    )
    p.set_defaults(run=cmd_list)


__all__ = ["add_parser", "cmd_list"]
