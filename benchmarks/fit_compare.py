"""Table 3.2 on this CPU: `dirax compare` on the bundled olympic-rings, Celtic-knot and TF
targets, Aδ against FD*, SPSA*, AD, CMA-ES, Nelder–Mead and Powell, in one run each.

Each shader is fitted at a CPU-sized resolution with 16 restarts; every baseline gets
`--budget-factor` x ours' loop time (so a "×" means: no success within that budget, not
never). The ratios are the best baseline's median success time (and expected time to
success) over ours'; where no baseline succeeded the ratio is reported as "> budget / ours".

    python benchmarks/fit_compare.py                       # all three, quick variant sets
    python benchmarks/fit_compare.py --shaders olympic_rings --full
    python benchmarks/fit_compare.py --write-results
"""

from __future__ import annotations

import argparse
import math
import time

import common

from dirax.optimize.compare import compare, markdown_table
from dirax.shaders import get

CASES = {
    # shader: (target, CPU-sized render size)
    "olympic_rings": ("examples/targets/olympic_rings.png", (120, 80)),
    "celtic_knot": ("examples/targets/celtic_knot.png", (160, 160)),
    "tf_raycast": ("examples/targets/tf_logo.png", (160, 160)),
}
# the dissertation's Table 3.2 for ours (GPU, 100 restarts x 2000 iterations), seconds
PAPER = {"olympic_rings": (1.4, 5.0), "celtic_knot": (2.3, 17.3), "tf_raycast": (4.3, 13.9)}
BASELINES = ("fd", "spsa", "ad", "cma-es", "nelder-mead", "powell")


def ratios(result) -> tuple[str, str]:
    """Best baseline / ours for median success time and expected time to success."""
    ours = result.runs["ours"].result.success
    out = []
    for key in ("median_success_time_s", "expected_time_to_success_s"):
        mine = ours.get(key)
        theirs = [run.result.success.get(key) for n, run in result.runs.items() if n in BASELINES]
        theirs = [t for t in theirs if t is not None and math.isfinite(t)]
        if mine is None:
            out.append("ours never succeeded")
        elif theirs:
            out.append(f"{min(theirs) / mine:.1f}x")
        else:
            out.append(f"> {result.budget_seconds / mine:.0f}x (no baseline succeeded)")
    return out[0], out[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shaders", nargs="+", default=list(CASES), choices=list(CASES))
    parser.add_argument("--restarts", type=int, default=16)
    parser.add_argument("--iters", type=int, default=500)
    parser.add_argument("--budget-factor", type=float, default=3.0)
    parser.add_argument("--full", action="store_true", help="all 10 FD* and 30 SPSA* variants")
    parser.add_argument("--methods", help="comma-separated subset (default: all)")
    parser.add_argument("--out", default="out/bench-compare")
    parser.add_argument("--write-results", action="store_true")
    args = parser.parse_args()
    sections = []
    methods = f", methods {args.methods}" if args.methods else ""
    for name in args.shaders:
        target, size = CASES[name]
        start = time.perf_counter()
        result = compare(
            get(name),
            target,
            size=size,
            restarts=args.restarts,
            iters=args.iters,
            out=f"{args.out}/{name}",
            budget_factor=args.budget_factor,
            quick=not args.full,
            methods=args.methods,
        )
        elapsed = time.perf_counter() - start
        median_ratio, expected_ratio = ratios(result)
        ours = result.runs["ours"].result.success
        paper_median, paper_expected = PAPER[name]
        text = markdown_table(result).split("\n", 2)[2].strip()  # without its title
        sections.append(
            f"### {name} ({size[0]}x{size[1]}, {args.restarts} restarts, {args.iters} "
            f"iterations, budget {args.budget_factor:g}x ours = {result.budget_seconds:.0f} s, "
            f"{'full' if args.full else 'quick'} variant sets{methods}; whole run {elapsed:.0f} s)"
            "\n\n"
            f"{text}\n\n"
            f"Best baseline / ours: median success time {median_ratio}, expected time to "
            f"success {expected_ratio} (goal: >= 10x). Ours here: median "
            f"{_s(ours.get('median_success_time_s'))}, expected "
            f"{_s(ours.get('expected_time_to_success_s'))} on this CPU; the dissertation's GPU: "
            f"{paper_median} s and {paper_expected} s (100 restarts, full resolution)."
        )
        print(sections[-1], flush=True)
        if args.write_results:  # one section per shader, so shaders can be rerun alone
            body = f"Machine: {common.machine_line()}\n\n{sections[-1]}"
            common.update_section(f"fit_compare_{name}", body)


def _s(value) -> str:
    return "never" if value is None else f"{value:.2f} s"


if __name__ == "__main__":
    main()
