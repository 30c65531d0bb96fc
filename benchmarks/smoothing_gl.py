"""Smoothing that pays (issue 19): the tuner with the GL timing harness, both harnesses' ratios.

For each planar scene asked for (default: the 7 base shaders on the plane without parallax),
a `tune_smoothing` run timed on headless GL (`dirax.tune.gl`: each variant's es300 shader on
Mesa llvmpipe, supersampling as a loop in the plain shader), then:

- the same analysis as `smoothing_tune.py` (ours vs Dorn-only, the pick at <= 10x no-AA
  time, supersampling's time at the pick's error: the equal-error cost ratio), in GL time;
- the same pick and the supersampling curve timed by the JAX harness (XLA on the CPU), so
  the equal-error ratio is given in both harnesses side by side;
- the pick is saved as `OUT/SCENE/pick.json` (a variant file) for `smoothing_residual.py`,
  which finds where its error comes from;
- generations per minute: the GL run's, and the JAX harness's estimated from the seconds
  it takes to score a few variants (XLA compile + timing) at the same population.

Run from the repository root (the machine's load changes every timing):

    python benchmarks/smoothing_gl.py --budget 90s --write
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from pathlib import Path

import common
from smoothing_tune import analyse, fmt, ss_time_at

from dirax import scenes
from dirax.tune import tune_smoothing
from dirax.tune.api import parse_budget
from dirax.tune.evaluate import Evaluator
from dirax.tune.variants import save_variant

SECTION = "smoothing_gl"
JAX_SS = (1, 2, 4, 8, 16, 32, 64)  # supersampling counts re-timed with JAX
PROBE = 3  # variants scored by a JAX evaluator to estimate its generations per minute


def jax_side(result, pick) -> dict:
    """The pick and the supersampling curve timed with JAX (errors are harness-free)."""
    ev = result.evaluator
    base = ev.time_in("jax")
    pick_time = ev.time_in("jax", pick.variant) / base
    errors = {s["n"]: s["error"] for s in result.supersampling}
    curve = [
        {"n": n, "error": errors[n], "time": ev.time_in("jax", samples=n) / ev.time_in("jax")}
        for n in JAX_SS
        if n in errors
    ]
    ss_time, exact = ss_time_at(curve, pick.error)
    return {"jax_pick_time": pick_time, "jax_ss_time": ss_time, "jax_exact": exact}


def jax_generations_per_minute(result, population: int, cache) -> float:
    """60 / (population x seconds per scored variant) for a JAX evaluator on a few variants."""
    ev = result.evaluator
    jax_ev = Evaluator(
        result.program,
        result.space,
        result.size,
        points=len(ev.points),
        cache_dir=cache,
        harness="jax",
    )
    variants = [m.variant for m in result.front][:PROBE]
    start = time.monotonic()
    for v in variants:
        jax_ev.score(v)
    per_variant = (time.monotonic() - start) / max(1, len(variants))
    return 60.0 / (population * per_variant)


def run_scene(program, args, budget, size, counts) -> dict:
    cache = Path(args.out) / program.name / "cache"
    result = tune_smoothing(
        program,
        budget=budget,
        population=args.population,
        generations=args.generations,
        size=size,
        points=args.points,
        mc_samples=counts,
        harness="gl",
        cache_dir=cache,
    )
    row = analyse(result)
    pick = result.pick(10.0)
    row |= jax_side(result, pick)
    row["jax_speedup"] = row["jax_ss_time"] / row["jax_pick_time"]
    save_variant(
        Path(args.out) / program.name / "pick.json",
        result.space,
        pick.variant,
        error=pick.error,
        time=pick.time,
    )
    row["pick_rules"] = dict(Counter(g.name for g in pick.variant))
    search = result.search
    row["gl_gens_per_min"] = 60.0 * search.generations / max(search.seconds, 1e-9)
    if args.jax_rate:
        row["jax_gens_per_min"] = jax_generations_per_minute(result, args.population, cache)
    return row


def report(rows: list[dict], args, wall: float) -> str:
    table = common.markdown_table(
        [
            "scene",
            "no-AA RMS",
            "ours min err",
            "Dorn min err",
            "ours / Dorn",
            "pick err",
            "pick time GL",
            "SS time GL",
            "SS / ours GL",
            "pick time JAX",
            "SS time JAX",
            "SS / ours JAX",
            "gens (evals)",
            "pick's rules",
        ],
        [
            [
                r["program"],
                fmt(r["no_aa_error"]),
                fmt(r["ours_min"]),
                fmt(r["dorn_min"]),
                fmt(r["ours_over_dorn"], 2),
                fmt(r["pick_error"]),
                f"{fmt(r['pick_time'])}x",
                ("" if r["ss_exact"] else "> ") + f"{fmt(r['ss_time'])}x",
                ("" if r["ss_exact"] else "> ") + fmt(r["speedup"], 2),
                f"{fmt(r['jax_pick_time'])}x",
                ("" if r["jax_exact"] else "> ") + f"{fmt(r['jax_ss_time'])}x",
                ("" if r["jax_exact"] else "> ") + fmt(r["jax_speedup"], 2),
                f"{r['generations']} ({r['evaluations']})",
                ", ".join(f"{k} {v}" for k, v in sorted(r["pick_rules"].items())),
            ]
            for r in rows
        ],
    )
    n = len(rows)
    gl10 = sum(r["speedup"] >= 10 for r in rows)
    jax10 = sum(r["jax_speedup"] >= 10 for r in rows)
    half = sum(r["ours_over_dorn"] <= 0.5 for r in rows)
    rates = [r["gl_gens_per_min"] for r in rows]
    jax_rates = [r["jax_gens_per_min"] for r in rows if "jax_gens_per_min" in r]
    lines = [
        f"Machine: {common.machine_line()}; no GPU; GL = Mesa llvmpipe through EGL; shared "
        f"with other jobs (load changes every timing). Command: `python "
        f"benchmarks/smoothing_gl.py {' '.join(args.argv)}` (whole run {wall / 60:.1f} min).",
        "",
        f"Budget per scene: {args.budget} for both searches (ours 75 %, Dorn-only 25 %), "
        f"population {args.population}, MC counts {args.mc_samples}; {args.points} ground-truth "
        f"points x 10 000 jittered samples (σ = 0.5 px); images {args.size}. Times relative to "
        "the plain shader in the same harness; pick = lowest-error front variant at <= 10x "
        "no-AA GL time; SS time = supersampling's time at the pick's error (log-log "
        'interpolation; ">": the pick is below every measured supersampling error).',
        "",
        table,
        "",
        f"- Equal-error AA >= 10x cheaper than supersampling: GL {gl10}/{n}, JAX {jax10}/{n} "
        f"(the issue asks >= 7 of 21).",
        f"- Ours' minimum error <= 0.5x Dorn-only's: {half}/{n} (the issue asks >= 15 of 21).",
        f"- Generations per minute, GL harness: {', '.join(fmt(v, 2) for v in rates)}"
        + (
            f"; JAX harness (estimated from {PROBE} scored variants): "
            f"{', '.join(fmt(v, 2) for v in jax_rates)}"
            if jax_rates
            else ""
        )
        + ".",
    ]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", default="90s", help="wall clock per scene (default 90s)")
    parser.add_argument("--shaders", help="comma-separated base shaders (default: all 7)")
    parser.add_argument("--parallax", default="none", help="comma-separated parallax kinds")
    parser.add_argument("--population", type=int, default=16)
    parser.add_argument("--generations", type=int, default=40)
    parser.add_argument("--points", type=int, default=400)
    parser.add_argument("--mc-samples", default="2,4,8,16")
    parser.add_argument("--size", default="480x320")
    parser.add_argument("--no-jax-rate", dest="jax_rate", action="store_false")
    parser.add_argument("--out", default="out/bench_smoothing_gl")
    parser.add_argument("--write", action="store_true", help="update benchmarks/RESULTS.md")
    args = parser.parse_args(argv)
    args.argv = sys.argv[1:] if argv is None else argv
    budget = parse_budget(args.budget)
    size = tuple(int(v) for v in args.size.lower().split("x"))
    counts = tuple(int(v) for v in args.mc_samples.split(","))
    names = args.shaders.split(",") if args.shaders else list(scenes.SHADER_NAMES)
    start = time.monotonic()
    rows = []
    for name in names:
        for parallax in args.parallax.split(","):
            row = run_scene(scenes.scene(name, "plane", parallax), args, budget, size, counts)
            rows.append(row)
            print(json.dumps({k: fmt(v) for k, v in row.items()}, default=str), flush=True)
    text = report(rows, args, time.monotonic() - start)
    print(text)
    if args.write:
        common.update_section(SECTION, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
