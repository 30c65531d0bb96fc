"""The RaymarchingLoop primitive on its two shaders: gradient error, time per gradient, memory
of the backward pass against the step count, and a reduced Table 3.2 (`dirax compare`).

Shaders `siggraph_logo` (43 parameters) and `tf_raymarch` (31), each in two builds: the
primitive's implicit-function-theorem rule (`gradient="implicit"`, "ours") and Aδ through the
unrolled loop (`gradient="unrolled"`). Everything at CPU-sized resolutions (--size, default
64x64, the shaders drawn over their own layouts). Sections:

1. time per gradient, one backend for all (NumPy; the JAX JIT of the unrolled Aδ graph alone
   takes ~80 s for tf_raymarch): ours, unrolled Aδ, FD (2n renders) and SPSA (2 renders);
   then ours, FD and SPSA on JAX (compile excluded);
2. peak memory of one Aδ backward pass (NumPy reference interpreter, which frees each value
   after its last use; one tile) at 64 and 256 sphere-tracing steps, ours vs unrolled;
3. the §2.9 gradient error (dx.metrics) along one random segment, reduced sample counts:
   ours, FD* and SPSA* (best of 3 steps); the unrolled build only with --unrolled-error (its
   three JIT compiles cost minutes per shader);
4. `dirax compare` (ours, O/wo, FD*, SPSA*; quick variant sets) on the bundled targets.

    python benchmarks/raymarch.py                  # all sections, ~10 min on 2 cores
    python benchmarks/raymarch.py --sections time memory --write-results
"""

from __future__ import annotations

import argparse
import importlib
import time
import tracemalloc

import common
import numpy as np

from dirax.analysis import analyze
from dirax.compile import compile_graph
from dirax.optimize import metrics as M
from dirax.optimize.compare import compare, markdown_table
from dirax.optimize.space import resampled

SHADERS = {
    "siggraph_logo": "examples/targets/siggraph_logo.png",
    "tf_raymarch": "examples/targets/tf_logo.png",
}


def build(name: str, size: int, steps: int = 64, gradient: str = "implicit"):
    module = importlib.import_module(f"dirax.shaders.{name}")
    return resampled(module.build(steps, gradient), (size, size))


def _median_time(fn, repeats: int = 3) -> float:
    fn()  # warm: compile, caches
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def section_time(size: int) -> str:
    rows = []
    for name in SHADERS:
        ours, unrolled = build(name, size), build(name, size, gradient="unrolled")
        cot = np.ones((size, size, 3), np.float32)
        n = sum(p.size for p in ours.params)

        def per(program, method, backend, repeats=3, cot=cot):
            def run():
                program.vjp({}, cot, method=method, backend=backend)

            return _median_time(run, repeats)

        t = {
            "ours": per(ours, "adelta", "numpy"),
            "unrolled": per(unrolled, "adelta", "numpy"),
            "fd": per(ours, "fd", "numpy", 1),
            "spsa": per(ours, "spsa", "numpy"),
        }
        j = {
            "ours": per(ours, "adelta", "jax"),
            "fd": per(ours, "fd", "jax", 1),
            "spsa": per(ours, "spsa", "jax"),
        }
        rows.append(
            [
                name,
                n,
                f"{1e3 * t['ours']:.0f}",
                f"{1e3 * t['unrolled']:.0f} ({t['unrolled'] / t['ours']:.1f}x)",
                f"{1e3 * t['fd']:.0f} ({t['fd'] / t['ours']:.1f}x)",
                f"{1e3 * t['spsa']:.0f} ({t['spsa'] / t['ours']:.1f}x)",
                f"{1e3 * j['ours']:.1f}",
                f"{1e3 * j['fd']:.0f} ({j['fd'] / j['ours']:.0f}x)",
                f"{1e3 * j['spsa']:.1f} ({j['spsa'] / j['ours']:.1f}x)",
            ]
        )
        print(rows[-1], flush=True)
    head = [
        "shader",
        "params",
        "ours, NumPy (ms)",
        "unrolled Aδ, NumPy",
        "FD, NumPy",
        "SPSA (1 dir.), NumPy",
        "ours, JAX (ms)",
        "FD, JAX",
        "SPSA, JAX",
    ]
    return (
        f"Time per gradient at {size}x{size}, 64 steps, median of 3 after a warm-up (FD: 1 "
        "run of 2n renders); ratios to ours on the same backend.\n\n"
        + common.markdown_table(head, rows)
    )


def _peak_live_fields(graph) -> int:
    """The most per-sample arrays alive at once when the NumPy interpreter runs `graph`: it
    evaluates graph.nodes in order and frees each value after its last use (outputs kept)."""
    dep = analyze(graph)
    last = {}
    for i, node in enumerate(graph.nodes):
        for s in node.src:
            last[s.id] = i
    keep = {o.id for o in graph.outputs}
    live, peak = set(), 0
    for i, node in enumerate(graph.nodes):
        if dep.axes[node.id]:  # varies over the grid: a full array
            live.add(node.id)
        peak = max(peak, len(live))
        for s in node.src:
            if last[s.id] == i and s.id not in keep:
                live.discard(s.id)
    return peak


def _peak_bytes(program, size: int) -> tuple[float, int, int]:
    graph = compile_graph(program, "adelta")  # transform outside the measurement
    cot = np.ones((size, size, 3), np.float32)
    tracemalloc.start()
    program.vjp({}, cot, method="adelta", backend="numpy")
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak / 2**20, len(graph.nodes), _peak_live_fields(graph)


def section_memory(size: int) -> str:
    rows = []
    for name in SHADERS:
        for gradient in ("implicit", "unrolled"):
            cells = [name, "ours" if gradient == "implicit" else "unrolled Aδ"]
            peaks, fields = [], []
            for steps in (64, 256):
                mib, nodes, live = _peak_bytes(build(name, size, steps, gradient), size)
                peaks.append(mib)
                fields.append(live)
                cells += [f"{mib:.1f}", f"{live}", f"{nodes}"]
            cells += [f"{peaks[1] / peaks[0]:.2f}x", f"{fields[1] / fields[0]:.2f}x"]
            rows.append(cells)
            print(rows[-1], flush=True)
    head = [
        "shader",
        "gradient",
        "64 steps: MiB",
        "live arrays",
        "nodes",
        "256 steps: MiB",
        "live arrays",
        "nodes",
        "MiB 256/64",
        "arrays 256/64",
    ]
    return (
        f"Peak memory of one Aδ backward pass: NumPy reference backend, float32, one tile of "
        f"{size}x{size}, which frees each value after its last use. MiB: tracemalloc's peak "
        "(arrays and the interpreter's per-node bookkeeping, which grows with the graph); live "
        "arrays: the most per-sample arrays alive at once in that schedule; nodes: the gradient "
        "graph (it holds the forward iterations in both builds).\n\n"
        + common.markdown_table(head, rows)
    )


def section_error(size: int, rhs: int, lhs: int, unrolled: bool) -> str:
    rows = []
    steps = (1e-2, 1e-3, 1e-4)
    for name in SHADERS:
        start = time.perf_counter()
        ours = build(name, size)
        options = dict(
            width=size, height=size, rhs_samples=rhs, lhs_samples=lhs, steps=steps, seed=0
        )
        res = M.gradient_errors(ours, None, ("adelta", "fd", "spsa", "ad"), **options)
        cells = [name, f"{res['adelta'].noise_floor:.2e}", f"{res['adelta'].mean:.2e}"]
        if unrolled:
            other = M.gradient_error(build(name, size, gradient="unrolled"), None, **options)
            same = np.allclose(other.rhs, res["adelta"].rhs)  # one segment, one RHS
            cells.append(f"{other.mean:.2e} ({other.mean / res['adelta'].mean:.2f}x)")
            assert same, "the unrolled build must see the same segment and RHS"
        else:
            cells.append("not run")
        for m in ("fd", "spsa", "ad"):
            cells.append(f"{res[m].mean:.2e} ({res[m].mean / res['adelta'].mean:.2f}x)")
        cells.append(f"{time.perf_counter() - start:.0f}")
        rows.append(cells)
        print(rows[-1], flush=True)
    head = ["shader", "RHS noise floor", "ours", "unrolled Aδ", "FD*", "SPSA*", "AD", "s"]
    return (
        f"§2.9 gradient error at {size}x{size} along one random segment (half-length 2e-3 "
        f"normalised), {rhs} RHS and {lhs} LHS samples (the paper: 1e5 / 1e4), FD*/SPSA* the "
        f"best of steps {steps}; ratios to ours (below 1: better than ours). Values near the "
        "RHS noise floor cannot be told apart.\n\n" + common.markdown_table(head, rows)
    )


def section_compare(size: int, restarts: int, iters: int, out: str) -> str:
    parts = []
    for name, target in SHADERS.items():
        module = importlib.import_module(f"dirax.shaders.{name}")
        start = time.perf_counter()
        result = compare(
            module.build(),
            target,
            size=(size, size),
            restarts=restarts,
            iters=iters,
            out=f"{out}/{name}",
            budget_factor=2.0,
            quick=True,
            methods="ours,o-wo,fd,spsa",
            progress=False,
        )
        text = markdown_table(result).split("\n", 2)[2].strip()
        parts.append(
            f"#### {name} ({size}x{size}, {restarts} restarts x {iters} iterations, budget 2x "
            f"ours; whole run {time.perf_counter() - start:.0f} s)\n\n{text}"
        )
        print(parts[-1], flush=True)
    return "\n\n".join(parts)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sections", nargs="+", default=["time", "memory", "error", "compare"])
    parser.add_argument("--shaders", nargs="+", default=list(SHADERS), choices=list(SHADERS))
    parser.add_argument("--size", type=int, default=64)
    parser.add_argument("--rhs", type=int, default=2000)
    parser.add_argument("--lhs", type=int, default=200)
    parser.add_argument("--unrolled-error", action="store_true")
    parser.add_argument("--restarts", type=int, default=4)
    parser.add_argument("--iters", type=int, default=150)
    parser.add_argument("--out", default="out/bench-raymarch")
    parser.add_argument("--write-results", action="store_true")
    args = parser.parse_args()
    for name in list(SHADERS):
        if name not in args.shaders:
            del SHADERS[name]
    suffix = "" if len(SHADERS) == 2 else "_" + "_".join(SHADERS)
    for section in args.sections:
        start = time.perf_counter()
        if section == "time":
            body = section_time(args.size)
        elif section == "memory":
            body = section_memory(args.size)
        elif section == "error":
            body = section_error(args.size, args.rhs, args.lhs, args.unrolled_error)
        elif section == "compare":
            body = section_compare(args.size, args.restarts, args.iters, args.out)
        else:
            raise SystemExit(f"unknown section {section!r}")
        elapsed = time.perf_counter() - start
        text = f"Machine: {common.machine_line()}; this section took {elapsed:.0f} s.\n\n{body}"
        print(text, flush=True)
        if args.write_results:
            common.update_section(f"raymarch_{section}{suffix}", text)


if __name__ == "__main__":
    main()
