"""Smoothing tuner on the planar benchmark scenes (spec ch. 5, T12 and T14 at a CPU budget).

For each planar scene of `dirax.scenes` (by default the 7 base shaders without parallax;
`--all` for the 21), a short `tune_smoothing` run (ours, then a Dorn-only search on a share
of the same budget) and the supersampling curve, then per shader:

- ours' minimum error relative to the Dorn-only front's minimum (T12: <= 0.5 on most);
- "ours": the lowest-error front variant at <= 10x no-AA time (spec T12's proposed rule),
  and the time supersampling needs for the same error (log-log interpolation of its measured
  curve), as a ratio to ours' time (T12: >= 10x on a third, > 1x on most);
- T14: does the short tune reduce aliasing: a variant at <= 10x no-AA time with error below
  no-AA (and, the spec's threshold, at most 50 % of it).

Errors are RMS against the Gaussian-jittered ground truth at `--points` random (x, y, t)
points; all errors and times are relative to the unsmoothed shader. Run from the repository
root:

    python benchmarks/smoothing_tune.py --budget 60s --write
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import common

from dirax import scenes
from dirax.tune import tune_smoothing
from dirax.tune.api import parse_budget

SECTION = "smoothing_tune"


def ss_time_at(ss: list[dict], error: float) -> tuple[float, bool]:
    """(time supersampling needs for `error`, exact?) from its measured curve: log-log
    interpolation up to the first n that reaches the error; (its largest time, False) when
    no measured n does (then the true time is larger)."""
    previous = None
    for s in ss:
        if s["error"] <= error:
            if previous is None or previous["error"] <= s["error"]:
                return s["time"], True
            f = math.log(previous["error"] / error) / math.log(previous["error"] / s["error"])
            t = math.exp(math.log(previous["time"]) + f * math.log(s["time"] / previous["time"]))
            return t, True
        previous = s
    return (ss[-1]["time"] if ss else math.nan), False


def analyse(result) -> dict:
    front, dorn = result.front, result.dorn_front
    ours_min = min(m.error for m in front)
    dorn_min = min(m.error for m in dorn) if dorn else math.nan
    dorn_best = min(dorn, key=lambda m: m.error) if dorn else None
    at_dorn_time = min(
        (m.error for m in front if dorn_best and m.time <= dorn_best.time), default=math.inf
    )
    pick = result.pick(10.0)
    ss_time, exact = ss_time_at(result.supersampling, pick.error)
    fast = [m for m in front if m.time <= 10.0]
    return {
        "program": result.program.name,
        "nodes": len(result.space),
        "no_aa_error": result.no_aa["error_abs"],
        "ours_min": ours_min,
        "dorn_min": dorn_min,
        "ours_over_dorn": ours_min / dorn_min if dorn else math.nan,
        "ours_at_dorn_time_le_dorn": bool(dorn_best) and at_dorn_time <= dorn_best.error,
        "pick_error": pick.error,
        "pick_time": pick.time,
        "ss_time": ss_time,
        "ss_exact": exact,
        "speedup": ss_time / pick.time,
        "below_no_aa": any(m.error < 1.0 for m in fast),
        "half_no_aa": any(m.error <= 0.5 for m in fast),
        "evaluations": len(result.archive),
        "generations": result.search.generations,
        "dorn_evaluations": len(result.dorn_search.archive) if result.dorn_search else 0,
        "failures": sum(1 for i in result.archive if not i.score.ok),
        "seconds": result.seconds,
    }


def fmt(v, digits=3) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.{digits}g}"
    return str(v)


def report(rows: list[dict], args, wall: float) -> str:
    table = common.markdown_table(
        [
            "shader",
            "expr. nodes",
            "no-AA RMS",
            "ours min err",
            "Dorn-only min err",
            "ours / Dorn",
            "ours (<=10x) err, time",
            "supersampling time at that err",
            "SS / ours time",
            "err < no AA",
            "err <= 0.5 no AA",
            "evals (gens) ours + Dorn",
        ],
        [
            [
                r["program"],
                r["nodes"],
                fmt(r["no_aa_error"]),
                fmt(r["ours_min"]),
                fmt(r["dorn_min"]),
                fmt(r["ours_over_dorn"], 2),
                f"{fmt(r['pick_error'])}, {fmt(r['pick_time'])}x",
                ("" if r["ss_exact"] else "> ") + f"{fmt(r['ss_time'])}x",
                ("" if r["ss_exact"] else "> ") + fmt(r["speedup"], 2),
                fmt(r["below_no_aa"]),
                fmt(r["half_no_aa"]),
                f"{r['evaluations']} ({r['generations']}) + {r['dorn_evaluations']}",
            ]
            for r in rows
        ],
    )
    n = len(rows)
    dorn_half = sum(r["ours_over_dorn"] <= 0.5 for r in rows)
    at_dorn = sum(r["ours_at_dorn_time_le_dorn"] for r in rows)
    faster10 = sum(r["speedup"] >= 10 for r in rows)
    faster = sum(r["speedup"] > 1 for r in rows)
    below = sum(r["below_no_aa"] for r in rows)
    half = sum(r["half_no_aa"] for r in rows)
    cmd = " ".join(args.argv)
    lines = [
        f"Machine: {common.machine_line()}; no GPU. Command: "
        f"`python benchmarks/smoothing_tune.py {cmd}` (whole run {wall / 60:.1f} min).",
        "",
        f"Budget per shader: {args.budget} of wall clock for the two searches together (ours "
        f"75 %, Dorn-only 25 %), population {args.population}, MC counts {args.mc_samples}; "
        f"ground truth at {args.points} random (x, y, t) points x 10 000 Gaussian-jittered "
        f"samples (σ = 0.5 px); images {args.size}. Errors and times are relative to the "
        "unsmoothed shader; time = one full image, JAX-jitted on the CPU.",
        "",
        table,
        "",
        f"- Ours' minimum error <= 0.5 x Dorn-only's: {dorn_half}/{n} shaders; at the time of "
        f"Dorn-only's lowest-error variant, ours' front error <= Dorn's: {at_dorn}/{n}.",
        f"- Supersampling needs >= 10x ours' time for ours' error (ours = lowest error at <= 10x "
        f'no-AA time): {faster10}/{n}; more time than ours: {faster}/{n} (">": ours is below '
        "every measured supersampling error, so the ratio is a lower bound).",
        f"- T14 (a short tune reduces aliasing): a variant at <= 10x no-AA time with error below "
        f"no-AA on {below}/{n} shaders; at most 50 % of no-AA error on {half}/{n}.",
    ]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", default="60s", help="wall clock per shader (default 60s)")
    parser.add_argument("--all", action="store_true", help="all 21 planar scenes")
    parser.add_argument("--shaders", help="comma-separated base shaders (default: all 7)")
    parser.add_argument("--population", type=int, default=12)
    parser.add_argument("--generations", type=int, default=20)
    parser.add_argument("--points", type=int, default=1000)
    parser.add_argument("--mc-samples", default="2,4,8,16")
    parser.add_argument("--size", default="480x320")
    parser.add_argument("--image-spp", type=int, default=200)
    parser.add_argument("--out", default="out/bench_smoothing_tune")
    parser.add_argument("--write", action="store_true", help="update benchmarks/RESULTS.md")
    args = parser.parse_args(argv)
    args.argv = sys.argv[1:] if argv is None else argv
    budget = parse_budget(args.budget)
    w, h = (int(v) for v in args.size.lower().split("x"))
    counts = tuple(int(v) for v in args.mc_samples.split(","))
    names = args.shaders.split(",") if args.shaders else list(scenes.SHADER_NAMES)
    parallaxes = scenes.PARALLAX if args.all else ("none",)
    start = time.monotonic()
    rows = []
    for name in names:
        for parallax in parallaxes:
            program = scenes.scene(name, "plane", parallax)
            out = Path(args.out) / program.name
            result = tune_smoothing(
                program,
                budget=budget,
                population=args.population,
                generations=args.generations,
                out=out,
                size=(w, h),
                points=args.points,
                image_spp=args.image_spp,
                mc_samples=counts,
            )
            row = analyse(result)
            rows.append(row)
            print(json.dumps({k: fmt(v) for k, v in row.items()}), flush=True)
    text = report(rows, args, time.monotonic() - start)
    print(text)
    if args.write:
        # the 21-scene run is its own section, beside the 7 base shaders'
        common.update_section(SECTION + ("_all" if args.all else ""), text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
