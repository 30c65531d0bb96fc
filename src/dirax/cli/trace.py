"""The `dirax trace` command: a program's trace as features (spec ch. 6), `dirax trace info`.

Part of the command line (`dirax.cli.main` registers `add_parser`); the facts come from
`dx.trace` (`dirax.learn.features`) and its `TraceLayout`: the channel count after each
reduction of §6.3.2, in the order they run, and with `--channels` every kept channel (node
id, op, the user's source line).
"""

from __future__ import annotations

from dirax.cli.args import SPEC_HELP
from dirax.errors import DiraxError
from dirax.loader import load_program


def parse_target(text: str) -> int | None:
    """--target: a channel count, or "all" (no subsampling)."""
    if text == "all":
        return None
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise DiraxError(f"--target takes a positive channel count or 'all', got {text!r}")
    return value


def cmd_trace_info(args, out) -> int:
    from dirax.learn.features import trace

    target = parse_target(args.target)
    program = load_program(args.shader)
    tr = trace(program, target, fill=args.fill)
    layout = tr.layout
    print(f"program      {program.name}", file=out)
    print(f"fill         {args.fill}", file=out)
    print(f"{'reduction':<56} channels", file=out)
    for label, count in layout.stages:
        print(f"  {label:<54} {count}", file=out)
    inner = len(layout) - layout.outputs
    print(
        f"channels     {len(layout)} ({layout.outputs} outputs + {inner} intermediates), "
        f"{len(layout) * 4} bytes per pixel",
        file=out,
    )
    print(f"fingerprint  {layout.fingerprint}", file=out)
    if args.channels:
        for channel in layout.channels:
            print(f"  {channel.describe()}", file=out)
    return 0


def add_parser(sub) -> None:
    """Register `dirax trace` (and its `info`) on an argparse subparsers object."""
    p = sub.add_parser(
        "trace",
        help="a program's trace (every kept intermediate) as learning features",
        description="Program traces (dissertation ch. 6): every intermediate value a program "
        "computes, reduced and subsampled to about 200 per-pixel features.",
    )
    commands = p.add_subparsers(dest="trace_command", metavar="SUBCOMMAND")
    commands.required = True
    info = commands.add_parser(
        "info",
        help="channel count after each reduction, and the kept channels",
        description="Show how many trace channels remain after each reduction (constants, "
        "built-in internals, constant offsets and scalings, iterative-improvement loop "
        "iterations, uniform subsampling) and, with --channels, each kept channel.",
    )
    info.add_argument("shader", metavar="SHADER", help=SPEC_HELP)
    info.add_argument(
        "--target",
        default="200",
        help="channels after uniform subsampling (default 200; 'all': no subsampling)",
    )
    info.add_argument(
        "--fill",
        choices=("final", "zero"),
        default="final",
        help="unused loop iterations / untaken branches: the final value (default) or 0",
    )
    info.add_argument("--channels", action="store_true", help="list every kept channel")
    info.set_defaults(run=cmd_trace_info)


__all__ = ["add_parser", "cmd_trace_info", "parse_target"]
