"""The `dirax compare` command: argument parsing and printing only.

Part of the command line (`dirax.cli.main` registers `add_parser`); the work is done by
`dirax.optimize.compare.compare`, which writes table.md, convergence.png, compare.json and a
folder per method; this module prints the table and where the files went.
"""

from __future__ import annotations

from pathlib import Path

from dirax.cli.args import add_target_arguments, optional_size
from dirax.loader import load_program
from dirax.optimize import rundir


def cmd_compare(args, out) -> int:
    from dirax.optimize.compare import compare, markdown_table

    program = load_program(args.shader)
    folder = Path(args.out or f"out/{program.name}-compare")
    with rundir.claim(folder, "compare", force=args.force):
        result = compare(
            program,
            args.target,
            size=optional_size(args.size),
            restarts=args.restarts,
            iters=args.iters,
            seed=args.seed,
            out=folder,
            methods=args.methods,
            budget_factor=args.budget_factor,
            quick=args.quick,
            progress=not args.quiet,
        )
    print(markdown_table(result), file=out)
    for name, path in result.files.items():
        print(f"wrote {path}{'/' if name in result.runs else ''}", file=out)
    return 0


def add_parser(sub) -> None:
    """Register `dirax compare` on an argparse subparsers object."""
    from dirax.optimize.compare import DEFAULT_BUDGET_FACTOR, METHODS

    p = sub.add_parser(
        "compare",
        help="compare Aδ with FD*, SPSA*, AD, CMA-ES, Nelder-Mead and Powell on one target",
        description="Fit SHADER to a target with Aδ (with and without random variables) and "
        "with its baselines under the same loss, restarts and time budget (Table 3.2 of the "
        "dissertation). Success: 2x ours' minimum error. Writes table.md, convergence.png, "
        "compare.json and each method's best variant's outputs into --out. --quick runs 2 "
        "step sizes of FD* (no random variables) and SPSA* (1 direction, no random "
        "variables) instead of 10 and 30 variants.",
    )
    add_target_arguments(p, "out/SHADER-compare", "iterations per restart of ours")
    p.add_argument(
        "--methods",
        metavar="A,B,...",
        help=f"methods to run (default: all): {','.join(METHODS)}; ours always runs",
    )
    p.add_argument(
        "--budget-factor",
        type=float,
        default=DEFAULT_BUDGET_FACTOR,
        metavar="F",
        help=f"each baseline may run F x ours' loop time (default {DEFAULT_BUDGET_FACTOR:g})",
    )
    p.add_argument("--quick", action="store_true", help="a reduced variant set (smoke runs)")
    p.add_argument("--force", action="store_true", help=rundir.FORCE_HELP)
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(run=cmd_compare)


__all__ = ["add_parser", "cmd_compare"]
