"""Tier B check B3 of spec ch. 6 §12: correcting one coarse boids step from its trace.

Runs `dirax.learn.boids_learn.learn_boids` (the same run as `dirax learn boids`) into OUT and
writes OUT/b3.json: the single-step error (normalised MSE) of ours (the whole trace of the
coarse step, K = 48), I/O (input and output state, K matched to equal weights) and naive (the
coarse step itself) at each m, and the checks: ours < I/O < naive at every m in [20, 64]
(hard), ours < I/O at m = 16, 96, 128 (hard in the spec: extrapolation), and the mean
ours / I/O over [20, 64] <= 0.9 (target).

    PYTHONPATH=src nice python benchmarks/learn_boids.py --steps 1200 --out out/bench_boids

The spec's scale (50k-200k states, 5k-20k steps at batch 256-1000) takes hours on 2 CPU
cores; the defaults fit about 15 minutes there. Pass other values and say which.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from dirax.learn.boids_learn import BoidsConfig, learn_boids
from dirax.optimize import rundir


def main() -> int:
    defaults = BoidsConfig()
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--steps", type=int, default=defaults.steps)
    p.add_argument("--batch", type=int, default=defaults.batch)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--train-flocks", type=int, default=defaults.train_flocks)
    p.add_argument("--rollout", type=int, default=defaults.rollout)
    p.add_argument("--out", default="out/bench_boids")
    args = p.parse_args()
    config = BoidsConfig(
        steps=args.steps,
        batch=args.batch,
        seed=args.seed,
        train_flocks=args.train_flocks,
        rollout=args.rollout,
        eval_every=max(1, args.steps // 12),
    )
    out = Path(args.out)
    from tqdm import tqdm

    bar = tqdm(total=args.steps, desc="boids", unit="step", file=sys.stderr)
    started = time.perf_counter()
    with rundir.claim(out, "learn", force=True):
        summary = learn_boids(out, config, lambda step, losses: bar.update(step - bar.n))
    bar.close()
    seconds = time.perf_counter() - started
    result = {"seconds": seconds, "errors": summary["errors"], "checks": summary["checks"]}
    result["models"] = {name: summary[name] for name in ("ours", "io")}
    result["config"] = summary["run"]["config"]
    rundir.write_text(out / "b3.json", json.dumps(result, indent=2) + "\n")
    print(f"{'m':>5} {'ours':>9} {'io':>9} {'naive':>9}  ours/io")
    for m, row in summary["errors"].items():
        ratio = row["ours"] / row["io"]
        print(f"{m:>5} {row['ours']:9.4f} {row['io']:9.4f} {row['naive']:9.4f}  {ratio:.3f}")
    for check, value in summary["checks"].items():
        print(f"{check}: {value}")
    print(f"{seconds:.0f} s, {summary['ours']['weights']} / {summary['io']['weights']} weights")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
