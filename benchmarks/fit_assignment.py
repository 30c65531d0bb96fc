"""Aδ's two assignments in a fit (issue 21): the same fits of the bundled olympic-rings and
Celtic-knot targets, same seeds and restarts, with assignment="average" (the dissertation's)
and "root" (each edge's jump in the pixels it crosses). Reports each run's best error after
a quarter, half and all of the iterations, and the median over restarts of the final error.

    python benchmarks/fit_assignment.py [--restarts 4] [--iters 150]
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

import dirax as dx
from dirax.shaders import get

HEADER = "| shader | assignment | best at 1/4 | at 1/2 | at end | median restart | loop s | all s |"
CASES = {
    "olympic_rings": ("examples/targets/olympic_rings.png", (96, 64)),
    "celtic_knot": ("examples/targets/celtic_knot.png", (96, 96)),
}


def run(shader: str, assignment: str, restarts: int, iters: int, seed: int) -> dict:
    target, size = CASES[shader]
    start = time.perf_counter()
    result = dx.fit(
        get(shader),
        target,
        size=size,
        restarts=restarts,
        iters=iters,
        seed=seed,
        progress=False,
        prune=False,
        assignment=assignment,
    )
    errors = np.asarray(result.errors, np.float64)  # (iterations, restarts), nan once stopped
    best = np.fmin.accumulate(np.nan_to_num(errors, nan=np.inf), axis=0)
    marks = {
        f"best_at_{q}": float(best[max(int(len(best) * q) - 1, 0)].min()) for q in (0.25, 0.5, 1.0)
    }
    return {
        "shader": shader,
        "assignment": assignment,
        **marks,
        "median_final": float(np.median(best[-1])),
        "mse": float(result.mse),
        "loop_seconds": float(np.nanmax(np.asarray(result.times, np.float64))),
        "seconds": time.perf_counter() - start,
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shaders", nargs="+", default=list(CASES), choices=list(CASES))
    parser.add_argument("--restarts", type=int, default=4)
    parser.add_argument("--iters", type=int, default=150)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", help="write the rows here")
    args = parser.parse_args(argv)
    rows = []
    print(HEADER)
    print("|---|---|---|---|---|---|---|---|")
    for shader in args.shaders:
        for assignment in ("average", "root"):
            r = run(shader, assignment, args.restarts, args.iters, args.seed)
            rows.append(r)
            print(
                f"| {shader} | {assignment} | {r['best_at_0.25']:.5f} | {r['best_at_0.5']:.5f} | "
                f"{r['best_at_1.0']:.5f} | {r['median_final']:.5f} | {r['loop_seconds']:.0f} | "
                f"{r['seconds']:.0f} |",
                flush=True,
            )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
