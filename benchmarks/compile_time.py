"""Trace and compile time of a program whose traced graph has >= 10,000 nodes (goal: under 5 s).

The program is a shader in the style of `olympic_rings` with many more rings: a Python loop
draws ring after ring, each moved and scaled by its own constants from a few shared
parameters, composited by depth with `dx.select` (about 30 IR nodes per ring). The number of
rings is chosen so the forward graph has at least --nodes nodes.

Stages, each timed on a fresh Program object so no cache hides work:

  trace           `prog.graph`: run the Python function with traced values, build and verify IR
  AD transform    `compile_graph(prog, "ad")` on an already traced program
  JAX forward     `jax_backend.lower(graph, grid)` + the first call (JAX tracing, XLA compile,
                  one run at a small grid), block_until_ready
  JAX AD graph    the same first call for the gradient graph (cotangent fields as inputs)

plus, for each JAX stage, a "stacked" variant that emulates a proposed backend change from
outside (every output leaves the jit as one stacked array); the stacked forward is also split
into jax.jit lowering to StableHLO and XLA compilation. JAX stages run in subprocesses capped
at --mem-gb of address space and --timeout seconds, since XLA can exhaust the machine's
memory on large graphs; a stage that hits either limit is reported as failed.

    python benchmarks/compile_time.py                  # >= 10,000 nodes, 64x64 grid
    python benchmarks/compile_time.py --quick          # >= 1,000 nodes
    python benchmarks/compile_time.py --write-results  # also update RESULTS.md
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import subprocess
import sys
import time

import common
import jax
import numpy as np

import dirax as dx
from dirax.backends import jax as jax_backend
from dirax.compile import compile_graph
from dirax.dsl.params import resolve

GOAL_S = 5.0  # trace + JAX compile of the forward graph


def many_rings(n_rings: int) -> dx.Program:
    """A fresh program drawing `n_rings` depth-composited rings from five shared parameters."""
    params = {
        "center": dx.param((32.0, 32.0)),
        "radius": dx.param(12.0, lo=1.0, hi=60.0),
        "ratio": dx.param(0.7, lo=0.0, hi=1.0),
        "tilt": dx.param(0.1, lo=-1.0, hi=1.0),
        "color": dx.param((0.9, 0.4, 0.2), lo=0.0, hi=1.0),
    }

    @dx.program(params=params, axes=("x", "y"), name=f"many_rings_{n_rings}")
    def rings(x, y, p):
        color = dx.vec3(1.0)
        z_acc = -1e4
        for i in range(n_rings):
            center = p.center + dx.vec2(20.0 * math.cos(1.3 * i), 20.0 * math.sin(0.7 * i))
            radius = p.radius * (1.0 + 0.001 * i)
            dist = dx.length(dx.vec2(x, y) - center)
            z = (x - center.x) * p.tilt * (1.0 + 0.01 * i) * (1.0 if i % 2 else -1.0)
            drawn = (dist < radius) & (dist > radius * p.ratio) & (z > z_acc)
            color = dx.select(drawn, p.color * (0.5 + 0.0005 * i), color)
            z_acc = dx.select(drawn, z, z_acc)
        return color

    return rings


def rings_for(nodes: int) -> int:
    """The number of rings whose traced graph has at least `nodes` nodes."""
    a, b = (len(many_rings(n).graph.nodes) for n in (10, 20))
    per_ring = (b - a) / 10
    n = max(1, math.ceil(10 + (nodes - a) / per_ring))
    while len(many_rings(n).graph.nodes) < nodes:
        n += 1
    return n


def inputs_for(graph, grid) -> dict[str, np.ndarray]:
    array_shape = tuple(reversed(grid))
    return {name: np.ones(array_shape, np.float32) for name in graph.inputs}


def child(stage: str, n_rings: int, grid: tuple[int, int]) -> dict:
    """Run one JAX compile stage on a fresh program (in this process) and return its timings.

    forward: dirax `lower(graph, grid)` + first call. ad: the same for the AD gradient graph.
    The `-stacked` variants are a proposed backend change, emulated from outside: every output
    leaves the jit as one stacked array (forward: fields as (C, H, W); ad: the per-sample
    gradient densities stacked, then summed in the same jit). forward-stacked also splits a
    fresh first call into jax lowering and XLA compile.
    """
    import jax.numpy as jnp

    from dirax.ir.graph import Graph, sums_of

    prog = many_rings(n_rings)
    values = resolve(prog.params, None, prog.name)
    ad = stage.startswith("ad")
    graph = compile_graph(prog, "ad" if ad else None)
    args = (values, inputs_for(graph, grid), np.uint32(0))

    def make(graph):
        if stage == "ad-stacked":  # the summed outputs as fields, summed after stacking
            assert sums_of(graph).pad == (0, 0)
            graph = Graph(
                graph.name,
                graph.outputs,
                graph.axes,
                graph.params,
                graph.output_names,
                inputs=graph.inputs,
            )
        fn = jax_backend.lower(graph, grid)
        if stage == "forward-stacked":
            return jax.jit(lambda *a: jnp.stack(fn(*a)[0], axis=0))
        if stage == "ad-stacked":
            return jax.jit(lambda *a: jnp.sum(jnp.stack(fn(*a)[0], axis=0), axis=(1, 2)))
        return fn

    out = {}
    t_lower, fn = common.timed(lambda: make(graph))
    t_first, _ = common.timed(lambda: jax.block_until_ready(fn(*args)))
    out["first_call_s"] = t_lower + t_first
    out["second_call_s"], _ = common.timed(lambda: jax.block_until_ready(fn(*args)))
    if stage == "forward-stacked":
        fn = make(many_rings(n_rings).graph)
        out["jax_lower_s"], lowered = common.timed(lambda: fn.lower(*args))
        out["xla_compile_s"], _ = common.timed(lambda: lowered.compile())
    out["max_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return out


def run_child(stage: str, n_rings: int, grid, mem_gb: float, timeout: float) -> dict:
    """`child(stage)` in a subprocess capped at `mem_gb` of address space and `timeout` s."""

    command = [sys.executable, __file__, "--child", stage, "--rings", str(n_rings)]
    command += ["--grid", *map(str, grid), "--mem-gb", str(mem_gb)]
    start = time.perf_counter()
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"failed": f"no result within {timeout:g} s"}
    elapsed = time.perf_counter() - start
    lines = [ln for ln in done.stdout.splitlines() if ln.startswith("{")]
    if done.returncode == 0 and lines:
        return json.loads(lines[-1])
    memory = any(w in done.stderr for w in ("bad_alloc", "MemoryError", "RESOURCE_EXHAUSTED"))
    why = f"out of memory (> {mem_gb:g} GB address space)" if memory else "crashed"
    tail = done.stderr.strip().splitlines()[-1:] or [""]
    return {"failed": f"{why} after {elapsed:.0f} s, exit {done.returncode}", "stderr": tail[0]}


def fmt(result: dict, key: str, digits: int = 2) -> str:
    """The value, or for a failed stage its reason in the first-call cell and a dash elsewhere."""
    if "failed" in result:
        return "failed: " + result["failed"] if key == "first_call_s" else "—"
    return f"{result[key]:.{digits}f}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--nodes", type=int, default=10_000, help="minimum forward graph size")
    parser.add_argument("--grid", type=int, nargs=2, default=(64, 64), metavar=("W", "H"))
    parser.add_argument("--mem-gb", type=float, default=8.0, help="address-space cap per child")
    parser.add_argument("--timeout", type=float, default=120.0, help="seconds per child")
    parser.add_argument("--quick", action="store_true", help="smoke run: >= 1,000 nodes")
    parser.add_argument("--write-results", action="store_true", help="update RESULTS.md")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    parser.add_argument("--rings", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    grid = tuple(args.grid)
    if args.child:
        common.cap_address_space(args.mem_gb)
        print(json.dumps(child(args.child, args.rings, grid)))
        return 0
    if args.quick:
        args.nodes = 1_000
    machine = common.machine_line()
    print(machine)

    n_rings = rings_for(args.nodes)
    prog = many_rings(n_rings)
    t_trace, graph = common.timed(lambda: prog.graph)
    forward_nodes = len(graph.nodes)
    prog = many_rings(n_rings)
    _ = prog.graph
    t_ad, ad_graph = common.timed(lambda: compile_graph(prog, "ad"))
    ad_nodes = len(ad_graph.nodes)
    print(f"{n_rings} rings: {forward_nodes} forward nodes, {ad_nodes} AD nodes")

    results = {}
    for stage in ("forward", "forward-stacked", "ad", "ad-stacked"):
        print(f"JAX stage {stage} ...", flush=True)
        results[stage] = run_child(stage, n_rings, grid, args.mem_gb, args.timeout)
        print("  ", results[stage], flush=True)
    fwd, stacked = results["forward"], results["forward-stacked"]
    ad, ad_stacked = results["ad"], results["ad-stacked"]

    size = f"{grid[0]}x{grid[1]}"
    headers = ["stage", "seconds", "peak RSS of the process (MB)", "graph nodes"]
    rows = [
        ["trace (prog.graph, incl. verify)", f"{t_trace:.2f}", "", forward_nodes],
        ["AD transform (compile_graph 'ad')", f"{t_ad:.2f}", "", ad_nodes],
        [
            f"JAX forward: lower + first call at {size}",
            fmt(fwd, "first_call_s"),
            fmt(fwd, "max_rss_mb", 0),
            forward_nodes,
        ],
        ["  (second call, for scale)", fmt(fwd, "second_call_s", 4), "", ""],
        [
            f"JAX forward, fields stacked in jit: lower + first call at {size}",
            fmt(stacked, "first_call_s"),
            fmt(stacked, "max_rss_mb", 0),
            forward_nodes,
        ],
        ["  of which jax.jit lowering to StableHLO", fmt(stacked, "jax_lower_s"), "", ""],
        ["  of which XLA compile", fmt(stacked, "xla_compile_s"), "", ""],
        ["  (second call, for scale)", fmt(stacked, "second_call_s", 4), "", ""],
        [
            f"JAX AD graph: lower + first call at {size}",
            fmt(ad, "first_call_s"),
            fmt(ad, "max_rss_mb", 0),
            ad_nodes,
        ],
        ["  (second call, for scale)", fmt(ad, "second_call_s", 4), "", ""],
        [
            f"JAX AD graph, outputs stacked in jit: lower + first call at {size}",
            fmt(ad_stacked, "first_call_s"),
            fmt(ad_stacked, "max_rss_mb", 0),
            ad_nodes,
        ],
        ["  (second call, for scale)", fmt(ad_stacked, "second_call_s", 4), "", ""],
    ]

    def total(result, *extra):
        return "n/a" if "failed" in result else f"{sum(extra) + result['first_call_s']:.2f}"

    rows += [
        ["total forward (trace + JAX forward)", total(fwd, t_trace), "", ""],
        ["total forward, fields stacked in jit", total(stacked, t_trace), "", ""],
        ["total gradient (trace + AD + JAX AD graph)", total(ad, t_trace, t_ad), "", ""],
        ["total gradient, outputs stacked in jit", total(ad_stacked, t_trace, t_ad), "", ""],
    ]
    print()
    print(common.text_table(headers, rows))

    def verdict(result):
        if "failed" in result:
            return f"failed ({result['failed']}), so it misses the {GOAL_S:g} s goal"
        t = t_trace + result["first_call_s"]
        return f"took {t:.2f} s ({'meets' if t < GOAL_S else 'misses'} the {GOAL_S:g} s goal)"

    def compile_s(result):
        return result["failed"] if "failed" in result else f"{result['first_call_s']:.2f} s"

    summary = (
        f"trace + JAX compile of the {forward_nodes}-node forward graph {verdict(fwd)}; with the "
        f"fields stacked in the jit it {verdict(stacked)}. JAX compile of the {ad_nodes}-node "
        f"AD graph: {compile_s(ad)} as is, {compile_s(ad_stacked)} with its outputs stacked. "
        f"Trace ({t_trace:.2f} s) and AD transform ({t_ad:.2f} s) are small next to JAX/XLA."
    )
    print(f"\n{summary}")

    if args.write_results:
        command = "python benchmarks/compile_time.py" + (" --quick" if args.quick else "")
        body = "\n\n".join(
            [
                f"`{command}` — {n_rings} rings, one run per stage, each on a fresh program; "
                f"JAX stages in subprocesses capped at {args.mem_gb:g} GB address space and "
                f"{args.timeout:g} s.",
                f"Machine: {machine}.",
                common.markdown_table(headers, rows),
                f"Result: {summary}",
            ]
        )
        common.update_section("compile_time", body)
    return 0


if __name__ == "__main__":
    sys.exit(main())
