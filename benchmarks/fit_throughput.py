"""Fitting throughput: restart-iterations per second, batched with jax.vmap vs one at a time.

One fit iteration of `olympic_rings` (random variables on, Aδ gradients, multi-scale loss,
Adam) for R restarts either as ONE jitted vmapped step over a batch of R (what `dx.fit`
does), or as R calls of the same step compiled for a batch of 1 (a Python loop over
restarts). Both variants are compiled before timing and timed round-robin in one run.

    python benchmarks/fit_throughput.py                 # 240x160, batches 1, 4, 16
    python benchmarks/fit_throughput.py --write-results
"""

from __future__ import annotations

import argparse
import time

import common
import jax
import jax.numpy as jnp
import numpy as np

from dirax.optimize.fit import FitConfig, Objective, fit_model, initial_state
from dirax.optimize.images import load_target
from dirax.shaders import olympic_rings

TARGET = "examples/targets/olympic_rings.png"


def make_step(size, restarts, seed=0):
    target = load_target(TARGET, size)
    config = FitConfig(size=size, restarts=restarts, seed=seed).validate()
    _, model = fit_model(olympic_rings, config)
    objective = Objective(model, target, config)
    rng = np.random.default_rng(seed)
    state = initial_state(objective, objective.space.random_inits(restarts, rng))
    treedef = jax.tree.structure(jax.vmap(objective.optimizer.init)(jnp.asarray(state.u)))
    opt = jax.tree.unflatten(treedef, [jnp.asarray(x) for x in state.opt_leaves])
    args = (
        jnp.asarray(state.u),
        opt,
        jnp.ones(restarts, dtype=bool),
        jnp.ones(objective.loss.n_terms, jnp.float32),
        jnp.arange(restarts, dtype=jnp.uint32),
        jax.random.split(jax.random.PRNGKey(0), restarts),
    )
    start = time.perf_counter()
    compiled = objective.step.lower(*args).compile()
    return compiled, args, time.perf_counter() - start, objective.space.size


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, nargs=2, default=(240, 160))
    parser.add_argument("--batches", type=int, nargs="+", default=(1, 4, 16))
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--write-results", action="store_true")
    args = parser.parse_args()
    size = tuple(args.size)
    single, single_args, single_compile, n = make_step(size, 1)
    rows = []
    for batch in args.batches:
        step, step_args, compile_s, _ = make_step(size, batch)
        jax.block_until_ready(step(*step_args))
        jax.block_until_ready(single(*single_args))
        batched_t, looped_t = [], []
        for _ in range(args.repeats):
            t = time.perf_counter()
            jax.block_until_ready(step(*step_args))
            batched_t.append(time.perf_counter() - t)
            t = time.perf_counter()
            for _ in range(batch):
                jax.block_until_ready(single(*single_args))
            looped_t.append(time.perf_counter() - t)
        b, lp = float(np.median(batched_t)), float(np.median(looped_t))
        rows.append((batch, b, lp, compile_s))
        print(
            f"batch {batch:3d}: vmapped {batch / b:7.1f} restart-it/s, loop {batch / lp:7.1f} "
            f"restart-it/s, ratio {lp / b:.2f}x (compile {compile_s:.1f} s)",
            flush=True,
        )
    lines = [
        f"Machine: {common.machine_line()}",
        "",
        f"`python benchmarks/fit_throughput.py`: olympic_rings with random variables "
        f"({n} optimised values), Aδ + multi-scale loss + Adam, {size[0]}x{size[1]}; one "
        "iteration for R restarts as one vmapped step vs R calls of the batch-1 step "
        f"(compiled in {single_compile:.1f} s), medians of {args.repeats}.",
        "",
        "| restarts R | vmapped: s / iteration | restart-it/s | loop of R: s | restart-it/s "
        "| vmapped / loop throughput | compile s |",
        "|---|---|---|---|---|---|---|",
    ]
    for batch, b, lp, c in rows:
        lines.append(
            f"| {batch} | {b:.4f} | {batch / b:.1f} | {lp:.4f} | {batch / lp:.1f} | "
            f"{lp / b:.2f}x | {c:.1f} |"
        )
    body = "\n".join(lines)
    print(body)
    if args.write_results:
        common.update_section("fit_throughput", body)


if __name__ == "__main__":
    main()
