"""`dirax learn boids`: argument parsing and printing only (registered by `cli.learn`).

The work is `dirax.learn.boids_learn.learn_boids` (ch. 6 §6.5.5.1: the trace of one coarse
boids step against the I/O and naive baselines). The run folder is claimed through
`optimize.rundir` (a folder holding a run is refused without --resume / --force); progress
goes to stderr through tqdm, the per-m errors and the files written to stdout.
"""

from __future__ import annotations

from pathlib import Path

from dirax.cli.args import check_seed
from dirax.optimize import rundir


def _steps(text: str) -> tuple[int, ...]:
    import argparse

    try:
        values = tuple(int(v) for v in text.split(","))
    except ValueError:
        message = f"expected step sizes such as 16,20,64; got {text!r}"
        raise argparse.ArgumentTypeError(message) from None
    return values


def _bar(total: int):
    """A tqdm bar on stderr, moved to each step the run reports, the losses beside it."""
    import sys

    from tqdm import tqdm

    bar = tqdm(total=total, desc="learn boids", unit="step", file=sys.stderr)

    def report(step: int, losses: dict) -> None:
        bar.update(step - bar.n)
        bar.set_postfix({name: round(value, 4) for name, value in losses.items()})
        if step >= total:
            bar.close()

    return report


def cmd_boids(args, out) -> int:
    from dirax.learn.boids_learn import BoidsConfig, learn_boids

    check_seed(args.seed)
    folder = Path(args.out or "out/boids")
    config = BoidsConfig(
        steps=args.steps,
        batch=args.batch,
        seed=args.seed,
        train_flocks=args.train_flocks,
        rollout=args.rollout,
        burn_in=args.burn_in,
        m_lo=args.m_lo,
        m_hi=args.m_hi,
        eval_steps=args.eval_steps,
        test_examples=args.test_examples,
        pool=args.pool,
        refresh=args.refresh,
        eval_every=args.eval_every or max(1, args.steps // 20),
        resume=args.resume,
    )
    config.check()  # bad settings are refused before the folder is claimed (or made)
    with rundir.claim(folder, "learn", force=args.force, resume=bool(args.resume)):
        summary = learn_boids(folder, config, _bar(args.steps))
    print(f"{'m':>5} {'ours':>10} {'io':>10} {'naive':>10}", file=out)
    for m, row in summary["errors"].items():
        print(f"{m:>5} {row['ours']:10.4f} {row['io']:10.4f} {row['naive']:10.4f}", file=out)
    for name in ("ours", "io"):
        entry = summary[name]
        print(f"{name:5s} {entry['inputs']} inputs per boid, K={entry['k']}, "
              f"{entry['weights']} weights", file=out)  # fmt: skip
    for check, value in summary["checks"].items():
        print(f"{check}: {value if isinstance(value, bool) else f'{value:.3f}'}", file=out)
    for name in ("summary.json", "curves.png", "checkpoint.npz", "whitening.npz"):
        print(f"wrote {folder / name}", file=out)
    return 0


def add_parser(apps) -> None:
    """Register `dirax learn boids` on the `learn` command's subparsers."""
    d = apps.add_parser(
        "boids",
        help="correct a coarse boids step from its trace (against I/O and naive)",
        description="Learn to correct one boids step of size m (40 boids) so that it matches m "
        "fine steps, from the whole trace of the coarse step, against the I/O baseline (its "
        "input and output state, equal weights) and the naive coarse step. Writes summary.json "
        "(error per m), curves.png (error against m), whitening.npz and checkpoint.npz to "
        "--out. A folder that holds an earlier run is refused (--resume continues a learn "
        "run, --force replaces it).",
    )
    d.add_argument("--steps", type=int, default=1200, help="training steps (default 1200)")
    d.add_argument("--batch", type=int, default=32, help="flocks per step (default 32)")
    d.add_argument("--seed", type=int, default=0, help="seed of flocks, batches, weights")
    d.add_argument("--out", help="output folder (default out/boids)")
    d.add_argument("--resume", action="store_true", help="continue the run in --out")
    d.add_argument("--force", action="store_true", help=rundir.FORCE_HELP)
    d.add_argument("--train-flocks", type=int, default=16, help="training rollouts (default 16)")
    d.add_argument("--rollout", type=int, default=1000, help="fine steps per flock (default 1000)")
    d.add_argument(
        "--burn-in", type=int, default=100, help="fine steps skipped first (default 100)"
    )
    d.add_argument("--m-lo", type=int, default=20, help="smallest training step size (default 20)")
    d.add_argument("--m-hi", type=int, default=64, help="largest training step size (default 64)")
    d.add_argument(
        "--eval-steps",
        type=_steps,
        default=(16, 20, 32, 48, 64, 96, 128),
        help="step sizes evaluated, comma-separated (default 16,20,32,48,64,96,128)",
    )
    d.add_argument("--test-examples", type=int, default=256, help="test flocks per m (default 256)")
    d.add_argument("--pool", type=int, default=1024, help="traced examples kept (default 1024)")
    d.add_argument("--refresh", type=int, default=16, help="new examples per step (default 16)")
    d.add_argument("--eval-every", type=int, help="steps between validations (default steps/20)")
    d.set_defaults(run=cmd_boids)
