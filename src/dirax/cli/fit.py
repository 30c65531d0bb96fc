"""The `dirax fit` command: argument parsing and printing only.

Part of the command line (`dirax.cli.main` registers `add_parser`); the work is done by
`dirax.optimize.session.fit`. The arguments it shares with `dirax compare` are
`dirax.cli.args.add_target_arguments`.
"""

from __future__ import annotations

import math
from pathlib import Path

from dirax.cli.args import (
    add_max_memory_argument,
    add_target_arguments,
    optional_size,
)
from dirax.errors import DiraxError
from dirax.loader import load_program
from dirax.optimize import rundir
from dirax.optimize.fit import METHODS, psnr_of_mse


def _seconds(value) -> str:
    return "never" if value is None or not math.isfinite(value) else f"{value:.2f} s"


def print_fit(result, out) -> None:
    s = result.success
    k = result.config.result_supersample
    w, h = result.config.size
    print(
        f"best restart {result.best_restart} at {w}x{h}: PSNR {result.psnr:.2f} dB against the "
        f"target with {k}x{k} samples per pixel (MSE {result.mse:.4g}); "
        f"{psnr_of_mse(result.mse_1spp):.2f} dB at 1 sample per pixel as fitted",
        file=out,
    )
    print(
        f"{s['succeeded']}/{s['restarts']} restarts reached 2x the best error; median success "
        f"time {_seconds(s['median_success_time_s'])}, expected time to success "
        f"{_seconds(s['expected_time_to_success_s'])} (loop {result.wall_seconds:.1f} s)",
        file=out,
    )
    dropped = [i for i, status in enumerate(result.status) if status == "dropped"]
    if dropped:
        print(f"dropped (non-finite loss): restarts {dropped}", file=out)
    if result.removed:
        print(f"pruned components: {', '.join(result.removed)}", file=out)
    for path in result.files.values():
        print(f"wrote {path}", file=out)


def cmd_fit(args, out) -> int:
    from dirax.optimize.session import fit

    program = load_program(args.shader)
    out_dir = Path(args.resume or args.out or f"out/{program.name}")
    if args.resume and args.out and Path(args.out) != Path(args.resume):
        raise DiraxError("--resume DIR continues the fit in DIR; drop --out or give the same DIR")
    # checked before the compile: a folder holding another run, a file, no write access
    with rundir.claim(out_dir, "fit", force=args.force, resume=bool(args.resume)):
        result = fit(
            program,
            args.target,
            size=optional_size(args.size),
            restarts=args.restarts,
            iters=args.iters,
            seed=args.seed,
            method=args.method,
            random_variables=not args.no_random,
            out=out_dir,
            resume=bool(args.resume),
            prune=not args.no_prune,
            progress=not args.quiet,
            learning_rate=args.lr,
            schedule=args.schedule,
            max_memory=args.max_memory,
        )
    print_fit(result, out)
    return 0


def add_parser(sub) -> None:
    """Register `dirax fit` on an argparse subparsers object."""
    p = sub.add_parser(
        "fit",
        help="fit a shader's parameters to a target image",
        description="Fit SHADER's parameters to a target image: multi-scale L2 loss, Adam, "
        "random restarts batched with jax.vmap, gradients by Aδ (default). Writes params.json, "
        "result.png, compare.png, convergence.png, history.csv and summary.json into --out; "
        "Ctrl-C leaves a checkpoint that --resume continues. A folder that holds an earlier "
        "run is refused (--resume continues a fit, --force replaces it).",
    )
    add_target_arguments(p, "out/SHADER", "iterations per restart")
    p.add_argument(
        "--method", choices=METHODS, default="adelta", help="gradient method (default adelta)"
    )
    p.add_argument(
        "--no-random", action="store_true", help="no random variables on Dirac parameters"
    )
    p.add_argument("--no-prune", action="store_true", help="keep every component")
    p.add_argument(
        "--lr",
        type=float,
        default=0.01,
        help="Adam learning rate, in units of each parameter's scale (default 0.01)",
    )
    p.add_argument(
        "--schedule",
        choices=("constant", "cosine"),
        default="constant",
        help="learning-rate schedule (default constant; cosine decays to 1%% over --iters)",
    )
    p.add_argument("--resume", metavar="DIR", help="continue the fit checkpointed in DIR")
    p.add_argument("--force", action="store_true", help=rundir.FORCE_HELP)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_max_memory_argument(p)
    p.set_defaults(run=cmd_fit)


__all__ = ["add_parser", "cmd_fit", "print_fit"]
