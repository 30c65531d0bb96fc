"""The `dirax synth-compare` command: argument parsing and printing only.

Part of the command line (`dirax.cli.main` registers `add_parser`); the work is done by
`dirax.audio.compare.compare` (Aδ beside AD, tanh + AD, NSGA-II and CMA-ES at equal wall time),
which writes summary.json, table.md, convergence.png and best_METHOD.wav; this module prints
the table and where the files went.
"""

from __future__ import annotations

from pathlib import Path

from dirax.cli.args import SYNTH_HELP, read_options, synth_for_target
from dirax.optimize import rundir


def cmd_synth_compare(args, out) -> int:
    from dirax.audio.compare import compare, markdown_table, parse_methods

    folder = Path(args.out or f"out/synth-compare/{Path(args.target).stem}")
    with rundir.claim(folder, "synth-compare", force=args.force):
        options = read_options(args.options)
        parse_methods(args.methods)  # an unknown name fails before the target is read
        synth, target = synth_for_target(args, options, "synth-compare", out)
        result = compare(
            synth,
            target,
            methods=args.methods,
            restarts=args.restarts,
            iters=args.iters,
            seed=args.seed,
            budget_factor=args.budget_factor,
            threshold=args.threshold,
            population=args.population,
            out=folder,
            progress=not args.quiet,
        )
    print(markdown_table(result), file=out)
    for path in result.files.values():
        print(f"wrote {path}", file=out)
    return 0


def add_parser(sub) -> None:
    """Register `dirax synth-compare` on an argparse subparsers object."""
    from dirax.audio.baselines import NSGA2_POPULATION
    from dirax.audio.compare import DEFAULT_BUDGET_FACTOR, METHODS

    p = sub.add_parser(
        "synth-compare",
        help="compare Aδ with AD, tanh + AD, NSGA-II and CMA-ES on one target sound",
        description="Match SYNTH to a target sound with Aδ (dx.audio.fit) and its baselines at "
        "equal wall time: plain AD (same pipeline), the tanh-smoothed synth + AD (what "
        "SynthAX/DiffMoog users do; FM synth only), NSGA-II (pymoo) and CMA-ES (cma) from the "
        "same starts. Every result is read out and judged on the sharp synth by the "
        "multi-resolution spectral distance relative to silence. Writes summary.json, "
        "table.md, convergence.png and best_METHOD.wav into --out.",
    )
    p.add_argument("synth", metavar="SYNTH", help=SYNTH_HELP)
    p.add_argument("--target", required=True, help="the sound to match (WAV, FLAC, OGG)")
    p.add_argument("--out", help="output folder (default: out/synth-compare/TARGET)")
    p.add_argument(
        "--methods",
        metavar="A,B,...",
        help=f"methods to run (default: all): {','.join(METHODS)}; adelta always runs",
    )
    p.add_argument("--restarts", type=int, default=8, help="restarts per method (default 8)")
    p.add_argument("--iters", type=int, default=200, help="iterations of Aδ (default 200)")
    p.add_argument("--seed", type=int, default=0, help="seed of starts and noise (default 0)")
    p.add_argument(
        "--budget-factor",
        type=float,
        default=DEFAULT_BUDGET_FACTOR,
        metavar="F",
        help=f"each baseline may run F x Aδ's loop time (default {DEFAULT_BUDGET_FACTOR:g})",
    )
    p.add_argument(
        "--threshold",
        type=float,
        help="success: relative distance below this (default 2 x the least over all restarts)",
    )
    p.add_argument(
        "--population",
        type=int,
        default=NSGA2_POPULATION,
        help=f"NSGA-II's (and CMA-ES's) population (default {NSGA2_POPULATION})",
    )
    p.add_argument("--options", metavar="FILE", help="JSON object of the FM synth's modules")
    p.add_argument("--rate", type=int, default=16000, help="working sample rate (default 16000)")
    p.add_argument("--force", action="store_true", help=rundir.FORCE_HELP)
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(run=cmd_synth_compare)


__all__ = ["add_parser", "cmd_synth_compare"]
