"""Trace and compile time of a program whose traced graph has >= 10,000 nodes (goal: under 5 s).

The program is a shader in the style of `olympic_rings` with many more rings: a Python loop
draws ring after ring, each moved and scaled by its own constants from a few shared
parameters, composited by depth with `dx.select` (about 30 IR nodes per ring). The number of
rings is chosen so the forward graph has at least --nodes nodes.

Stages, each timed on a fresh Program object so no cache hides work:

  trace           `prog.graph`: run the Python function with traced values, build and verify IR
  AD transform    `compile_graph(prog, "ad")` on an already traced program
  JAX forward     `jax_backend.lower(graph, grid)` + the first call (JAX tracing, XLA compile,
                  one run at a small grid), block_until_ready; split into jax.jit lowering to
                  StableHLO and XLA compilation on another fresh program
  JAX AD graph    the same first call for the gradient graph (cotangent fields as inputs)

    python benchmarks/compile_time.py                  # >= 10,000 nodes, 64x64 grid
    python benchmarks/compile_time.py --quick          # >= 1,000 nodes
    python benchmarks/compile_time.py --write-results  # also update RESULTS.md
"""

from __future__ import annotations

import argparse
import math
import sys

import common
import jax
import numpy as np

import dirax as dx
from dirax.backends import jax_backend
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


def first_call(graph, grid, params) -> tuple[float, float]:
    """(seconds for lower() + the first call, seconds for a second call) at `grid`."""
    inputs, seed = inputs_for(graph, grid), np.uint32(0)

    def call(fn):
        return jax.block_until_ready(fn(params, inputs, seed))

    first, fn = common.timed(lambda: jax_backend.lower(graph, grid))
    t, _ = common.timed(lambda: call(fn))
    again, _ = common.timed(lambda: call(fn))
    return first + t, again


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--nodes", type=int, default=10_000, help="minimum forward graph size")
    parser.add_argument("--grid", type=int, nargs=2, default=(64, 64), metavar=("W", "H"))
    parser.add_argument("--quick", action="store_true", help="smoke run: >= 1,000 nodes")
    parser.add_argument("--write-results", action="store_true", help="update RESULTS.md")
    args = parser.parse_args(argv)
    if args.quick:
        args.nodes = 1_000
    grid = tuple(args.grid)
    machine = common.machine_line()
    print(machine)

    n_rings = rings_for(args.nodes)
    values = resolve(many_rings(1).params, None, "many_rings")

    prog = many_rings(n_rings)
    t_trace, graph = common.timed(lambda: prog.graph)
    forward_nodes = len(graph.nodes)

    prog = many_rings(n_rings)
    _ = prog.graph
    t_ad, ad_graph = common.timed(lambda: compile_graph(prog, "ad"))
    ad_nodes = len(ad_graph.nodes)

    t_fwd, t_fwd_run = first_call(many_rings(n_rings).graph, grid, values)

    # the same first call, split: jax tracing + lowering to StableHLO, then XLA compilation
    graph = many_rings(n_rings).graph
    fn = jax_backend.lower(graph, grid)
    call_args = (values, inputs_for(graph, grid), np.uint32(0))
    t_jax_lower, lowered = common.timed(lambda: fn.lower(*call_args))
    t_xla, _ = common.timed(lambda: lowered.compile())

    prog = many_rings(n_rings)
    t_bwd, t_bwd_run = first_call(compile_graph(prog, "ad"), grid, values)

    total_fwd = t_trace + t_fwd
    total_grad = t_trace + t_ad + t_bwd
    headers = ["stage", "seconds", "graph nodes"]
    rows = [
        ["trace (prog.graph, incl. verify)", f"{t_trace:.2f}", forward_nodes],
        ["AD transform (compile_graph 'ad')", f"{t_ad:.2f}", ad_nodes],
        [f"JAX forward: lower + first call at {grid[0]}x{grid[1]}", f"{t_fwd:.2f}", ""],
        ["  of which jax.jit lowering to StableHLO", f"{t_jax_lower:.2f}", ""],
        ["  of which XLA compile", f"{t_xla:.2f}", ""],
        ["  (second call, for scale)", f"{t_fwd_run:.4f}", ""],
        [f"JAX AD graph: lower + first call at {grid[0]}x{grid[1]}", f"{t_bwd:.2f}", ""],
        ["  (second call, for scale)", f"{t_bwd_run:.4f}", ""],
        ["**total forward** (trace + JAX forward)", f"{total_fwd:.2f}", ""],
        ["total gradient (trace + AD + JAX AD graph)", f"{total_grad:.2f}", ""],
    ]
    print(f"\n{n_rings} rings, {forward_nodes} forward nodes, {ad_nodes} AD nodes\n")
    print(common.text_table(headers, rows))
    met = "meets" if total_fwd < GOAL_S else "misses"
    summary = (
        f"trace + JAX compile of the {forward_nodes}-node forward graph took {total_fwd:.2f} s "
        f"({met} the {GOAL_S:g} s goal); the {ad_nodes}-node AD graph adds {t_ad:.2f} s of "
        f"transform and {t_bwd:.2f} s of JAX compile."
    )
    print(f"\n{summary}")

    if args.write_results:
        command = "python benchmarks/compile_time.py" + (" --quick" if args.quick else "")
        body = "\n\n".join(
            [
                f"`{command}` — {n_rings} rings, one run per stage, each on a fresh program.",
                f"Machine: {machine}.",
                common.markdown_table(headers, rows),
                f"Result: {summary}",
            ]
        )
        common.update_section("compile_time", body)
    return 0


if __name__ == "__main__":
    sys.exit(main())
