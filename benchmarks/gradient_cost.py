"""Cost of one gradient of the 80-parameter `olympic_rings` program on CPU JAX, against peers.

Every variant is a jitted function compiled ahead of time (`.lower(...).compile()`, timed as
its compile) and then timed round-robin in the same run (`common.interleaved_times`):

  forward          `jax_backend.lower(compile_graph(prog), grid)`: one render (3 fields)
  Aδ vjp           the lowered Aδ gradient graph (`compile_graph(prog, "adelta")`) with the
                   cotangent fields as inputs: forward and backward in one call (it recomputes
                   the forward), returning the 80 summed gradient components; lowered
                   sparsely (`backends.jax.sparse`: AD over the grid, the full graph only at
                   the samples near an edge)
  Aδ vjp, dense lowering   the same graph through `jax_backend.lower_dense` (every sample in
                   full, as before the sparse lowering), for the speed-up in the same run
  AD vjp           the same for dirax's classic AD graph ("ad")
  jax.grad         JAX's own reverse mode of sum(cot * render) through the lowered forward
                   (jumps through jnp.where get no gradient: only the colours get one)
  FD (2n renders)  what central differences need for n = 80 components: 160 forward calls,
                   each blocked on (timed as a loop, not as 160 x the forward median)
  disk forward / disk Aδ vjp   a 3-parameter white disk (cx, cy, r) over the same grid, to
                   show the Aδ cost does not grow with the number of parameters
  NumPy forward / NumPy Aδ vjp   the same two graphs on dirax's NumPy reference backend
                   (float32, one node at a time, each value computed once): a diagnostic of
                   what the JAX/XLA lowering costs on top of the graph itself

Ratios: Aδ / forward (goal <= 4), Aδ / jax.grad (goal <= 2), and the O(1)-in-parameters rows:
Aδ(80 params) / Aδ(disk), each program's Aδ / its own forward, FD / Aδ.

Memory: each of forward, Aδ vjp and AD vjp runs once in its own subprocess (capped at
--mem-gb of address space) that loads the executable the parent compiled (serialised with
`jax.experimental.serialize_executable`, so the child compiles nothing) and its arguments,
resets its peak RSS (`/proc/self/clear_refs`), makes one call and reports peak RSS minus the
RSS before the call. The parent also reports the RSS peak of each XLA compile above the RSS
before it.

    python benchmarks/gradient_cost.py                   # 960x640 (olympic_rings' own size)
    python benchmarks/gradient_cost.py --size 240 160    # the same picture, 4x coarser
    python benchmarks/gradient_cost.py --quick           # 120x80, few repeats
    python benchmarks/gradient_cost.py --write-results   # also update RESULTS.md
"""

from __future__ import annotations

import argparse
import json
import pickle
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import common
import jax
import jax.numpy as jnp
import numpy as np

import dirax as dx
from dirax.backends import jax as jax_backend
from dirax.backends import numpy_ref
from dirax.compile import compile_graph
from dirax.dsl.params import resolve
from dirax.shaders import olympic_rings

GOAL_FORWARD = 4.0  # Aδ vjp / forward
GOAL_JAX = 2.0  # Aδ vjp / jax.grad
NATIVE = (960, 640)
MEMORY_KINDS = ("forward", "adelta", "ad")


def rings_program(size: tuple[int, int]) -> dx.Program:
    """olympic_rings at its own 960x640, or the same picture over a coarser grid."""
    if tuple(size) == NATIVE:
        return olympic_rings
    scale = NATIVE[0] // size[0]
    if size[0] * scale != NATIVE[0] or size[1] * scale != NATIVE[1]:
        raise SystemExit(f"--size must be 960x640 divided by an integer, got {size}")
    from gradient_error import scaled_rings

    return scaled_rings(scale)


def disk_program(size: tuple[int, int]) -> dx.Program:
    w, h = size
    span = float(max(w, h))

    @dx.program(
        params={
            "cx": dx.param(0.5 * w + 0.37, lo=0.0, hi=span),
            "cy": dx.param(0.5 * h - 0.21, lo=0.0, hi=span),
            "r": dx.param(0.3 * h + 0.13, lo=1.0, hi=span),
        },
        name="disk3",
    )
    def disk3(x, y, p):
        return dx.select((x - p.cx) ** 2 + (y - p.cy) ** 2 < p.r**2, 1.0, 0.0)

    return disk3


def device_params(prog) -> dict:
    values = resolve(prog.params, None, prog.name)
    return {k: jnp.asarray(v, jnp.float32) for k, v in values.items()}


def cotangent(prog, size, seed=0) -> jax.Array:
    w, h = size
    channels = max(prog.output_size, 1)
    rng = np.random.default_rng(seed)
    return jnp.asarray(rng.uniform(-1.0, 1.0, size=(channels, h, w)), jnp.float32)


def variant(kind: str, prog, size):
    """(jitted fn, args) for one variant; the same args in parent and memory child."""
    params = device_params(prog)
    cot = cotangent(prog, size)
    seed = np.uint32(0)
    if kind == "forward":
        return jax_backend.lower(compile_graph(prog), tuple(size)), (params, {}, seed)
    if kind in ("adelta", "ad", "adelta-dense"):
        graph = compile_graph(prog, kind.removesuffix("-dense"))
        inputs = {f"cot:{c}": cot[c] for c in range(cot.shape[0])}
        lowering = jax_backend.lower_dense if kind == "adelta-dense" else jax_backend.lower
        return lowering(graph, tuple(size)), (params, inputs, seed)
    if kind == "jax.grad":
        fwd = jax_backend.lower(compile_graph(prog), tuple(size))

        def loss(params, cot):
            fields, _ = fwd(params, {}, np.uint32(0))
            return jnp.sum(cot * fields)

        return jax.jit(jax.grad(loss)), (params, cot)
    raise ValueError(kind)


def rss_mb() -> tuple[float, float]:
    """(current RSS, peak RSS since the last reset) of this process, MB."""
    text = Path("/proc/self/status").read_text()
    rss = int(re.search(r"VmRSS:\s+(\d+)", text).group(1)) / 1024
    hwm = int(re.search(r"VmHWM:\s+(\d+)", text).group(1)) / 1024
    return rss, hwm


def reset_peak() -> bool:
    try:
        Path("/proc/self/clear_refs").write_text("5")
        return True
    except OSError:
        return False


def compile_one(fn, args) -> tuple[object, float, float | None, int]:
    """(compiled, seconds, peak RSS above the RSS before in MB, HLO instructions before XLA's
    optimisation) of one AOT lowering + compile."""
    before, _ = rss_mb()
    can_reset = reset_peak()
    t0 = time.perf_counter()
    lowered = fn.lower(*args)
    compiled = lowered.compile()
    seconds = time.perf_counter() - t0
    _, peak = rss_mb()
    return compiled, seconds, (peak - before) if can_reset else None, instructions(lowered)


INSTRUCTION = re.compile(r"= \S+ [a-z][a-z\-]*\(")


def instructions(stage) -> int:
    """HLO instructions (all computations) in a lowered or compiled stage's text."""
    text = stage.as_text("hlo") if hasattr(stage, "compile") else stage.as_text()
    return len(INSTRUCTION.findall(text))


def fusions(compiled) -> int:
    text = compiled.as_text()
    entry = text[text.index("ENTRY") :] if "ENTRY" in text else text
    return len(re.findall(r"\bfusion\(", entry))


def save_executable(path: Path, compiled, args) -> float:
    """Pickle the compiled executable and its arguments for a memory child; returns the
    serialised executable's size in MB."""
    from jax.experimental import serialize_executable

    host_args = jax.tree_util.tree_map(np.asarray, args)
    payload = serialize_executable.serialize(compiled)
    path.write_bytes(pickle.dumps((payload, host_args)))
    return len(payload[0]) / 2**20


def child(path: str) -> dict:
    """Memory child: load the parent's executable and arguments, reset peak RSS, one call."""
    from jax.experimental import serialize_executable

    t0 = time.perf_counter()
    (payload, in_tree, out_tree), host_args = pickle.loads(Path(path).read_bytes())
    compiled = serialize_executable.deserialize_and_load(payload, in_tree, out_tree)
    load_s = time.perf_counter() - t0
    args = jax.block_until_ready(jax.device_put(host_args))
    before, _ = rss_mb()
    reset_peak()
    t0 = time.perf_counter()
    out = jax.block_until_ready(compiled(*args))
    call_s = time.perf_counter() - t0
    _, peak = rss_mb()
    leaves = jax.tree_util.tree_leaves(out)
    return {
        "load_s": load_s,
        "call_s": call_s,
        "rss_before_mb": before,
        "peak_mb": peak,
        "delta_mb": peak - before,
        "output_mb": sum(x.size * x.dtype.itemsize for x in leaves) / 2**20,
    }


def run_child(path: Path, mem_gb: float, timeout: float) -> dict:
    command = [sys.executable, __file__, "--child", str(path), "--mem-gb", str(mem_gb)]
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"failed": f"no result within {timeout:g} s"}
    lines = [ln for ln in done.stdout.splitlines() if ln.startswith("{")]
    if done.returncode == 0 and lines:
        return json.loads(lines[-1])
    tail = done.stderr.strip().splitlines()[-1:] or [""]
    return {"failed": f"exit {done.returncode}: {tail[0][:200]}"}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--size", type=int, nargs=2, default=list(NATIVE), metavar=("W", "H"))
    parser.add_argument("--repeats", type=int, default=None, help="Aδ repeats (default by size)")
    parser.add_argument("--mem-gb", type=float, default=10.0, help="address-space cap per child")
    parser.add_argument("--timeout", type=float, default=600.0, help="seconds per memory child")
    parser.add_argument("--no-memory", action="store_true", help="skip the memory children")
    parser.add_argument("--quick", action="store_true", help="smoke run: 120x80, few repeats")
    parser.add_argument("--write-results", action="store_true", help="update RESULTS.md")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        common.cap_address_space(args.mem_gb)
        print(json.dumps(child(args.child)))
        return 0
    if args.quick:
        args.size = [120, 80]
    size = tuple(args.size)
    pixels = size[0] * size[1]
    slow_repeats = args.repeats or max(3, min(20, int(2e6 / pixels)))
    fast_repeats = 4 * slow_repeats if not args.quick else 5
    machine = common.machine_line()
    print(machine, flush=True)
    scratch = Path(tempfile.mkdtemp(prefix="dirax_gradient_cost_"))
    try:
        return measure(args, size, machine, scratch, slow_repeats, fast_repeats)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def measure(args, size, machine, scratch: Path, slow_repeats, fast_repeats) -> int:
    from gradient_error import source_state

    source = source_state()  # at the start: others may edit src/ while this runs
    rings, disk = rings_program(size), disk_program(size)
    n = sum(s.size for s in rings.params)
    n_disk = sum(s.size for s in disk.params)
    nodes = {
        "forward": len(compile_graph(rings).nodes),
        "adelta": len(compile_graph(rings, "adelta").nodes),
        "adelta-dense": len(compile_graph(rings, "adelta").nodes),
        "ad": len(compile_graph(rings, "ad").nodes),
    }
    plan = [
        ("forward", rings, "forward"),
        ("Aδ vjp", rings, "adelta"),
        ("AD vjp", rings, "ad"),
        ("jax.grad", rings, "jax.grad"),
        ("disk forward", disk, "forward"),
        ("disk Aδ vjp", disk, "adelta"),
        ("Aδ vjp, dense lowering", rings, "adelta-dense"),
    ]
    compiled, compile_rows, outs = {}, {}, {}
    for label, prog, kind in plan:
        fn, fargs = variant(kind, prog, size)
        print(f"compiling {label} ...", flush=True)
        exe, seconds, peak, hlo_before = compile_one(fn, fargs)
        compiled[label] = (exe, fargs)
        compile_rows[label] = {
            "seconds": seconds,
            "peak_mb": peak,
            "fusions": fusions(exe),
            "hlo": (hlo_before, instructions(exe)),
        }
        print(f"  {seconds:.1f} s, compile RSS peak +{peak or 0:.0f} MB", flush=True)
        outs[label] = jax.block_until_ready(exe(*fargs))
        if prog is rings and kind in MEMORY_KINDS and not args.no_memory:
            compile_rows[label]["exe_mb"] = save_executable(scratch / f"{kind}.pkl", exe, fargs)

    # correctness check: the colour components are continuous, so Aδ, AD, jax.grad agree there
    sums_adelta = np.asarray(outs["Aδ vjp"][1], np.float64)
    sums_ad = np.asarray(outs["AD vjp"][1], np.float64)
    grads = outs["jax.grad"]
    flat_jax = np.concatenate([np.asarray(grads[s.name]).reshape(-1) for s in rings.params])
    colour = np.concatenate([np.full(s.size, s.name.endswith("color"), bool) for s in rings.params])
    scale = np.abs(sums_ad[colour]).max() or 1.0
    k, m = int(colour.sum()), int((~colour).sum())
    check = {
        f"Aδ vs AD on the {k} colour components, max relative difference": float(
            np.abs(sums_adelta - sums_ad)[colour].max() / scale
        ),
        "jax.grad vs AD on the colours, max relative difference": float(
            np.abs(flat_jax - sums_ad)[colour].max() / scale
        ),
        f"AD on the {m} other (Dirac) components, max |g|": float(np.abs(sums_ad[~colour]).max()),
        f"Aδ nonzero components among those {m}": int(np.count_nonzero(sums_adelta[~colour])),
    }
    print("check:", check, flush=True)

    fwd_exe, fwd_args = compiled["forward"]
    base = {k: np.asarray(v) for k, v in fwd_args[0].items()}
    moved = []
    for spec in rings.params:
        for i in range(spec.size):
            for sign in (1.0, -1.0):
                p = {k: v.copy() for k, v in base.items()}
                p[spec.name][i] += sign * 1e-2
                moved.append({k: jnp.asarray(v) for k, v in p.items()})

    def fd_loop():
        for p in moved:
            jax.block_until_ready(fwd_exe(p, {}, np.uint32(0)))

    np_values = resolve(rings.params, None, rings.name)
    np_cot = {f"cot:{c}": np.asarray(v) for c, v in enumerate(cotangent(rings, size))}
    np_graphs = {"forward": compile_graph(rings), "adelta": compile_graph(rings, "adelta")}

    def numpy_call(kind):
        inputs = np_cot if kind == "adelta" else None
        graph = np_graphs[kind]
        return lambda: numpy_ref.evaluate(graph, size, np_values, inputs, seed=0, dtype=np.float32)

    np_sums = np.asarray(numpy_call("adelta")().sums, np.float64)
    dense_sums = np.asarray(outs["Aδ vjp, dense lowering"][1], np.float64)
    check["dense vs sparse JAX Aδ, max relative difference"] = float(
        np.abs(dense_sums - sums_adelta).max() / (np.abs(sums_adelta).max() or 1.0)
    )
    check["NumPy Aδ vs JAX Aδ, max relative difference"] = float(
        np.abs(np_sums - sums_adelta).max() / (np.abs(sums_adelta).max() or 1.0)
    )

    def call(label):
        exe, fargs = compiled[label]
        return lambda: jax.block_until_ready(exe(*fargs))

    cases = [
        ("forward", call("forward"), fast_repeats),
        ("Aδ vjp", call("Aδ vjp"), fast_repeats),
        ("AD vjp", call("AD vjp"), fast_repeats),
        ("jax.grad", call("jax.grad"), fast_repeats),
        (f"FD ({2 * n} forward renders)", fd_loop, slow_repeats),
        ("disk forward", call("disk forward"), fast_repeats),
        ("disk Aδ vjp", call("disk Aδ vjp"), fast_repeats),
        ("NumPy forward", numpy_call("forward"), slow_repeats),
        ("NumPy Aδ vjp", numpy_call("adelta"), slow_repeats),
        ("Aδ vjp, dense lowering", call("Aδ vjp, dense lowering"), slow_repeats),
    ]
    print(f"timing ({slow_repeats} / {fast_repeats} repeats, round-robin) ...", flush=True)
    times = common.interleaved_times(cases, warmup=1)
    med = {k: common.median(v) for k, v in times.items()}
    low = {k: min(v) for k, v in times.items()}
    fd_label = cases[4][0]

    memory = {}
    if not args.no_memory:
        for kind in MEMORY_KINDS:
            print(f"memory child {kind} ...", flush=True)
            memory[kind] = run_child(scratch / f"{kind}.pkl", args.mem_gb, args.timeout)
            print("  ", memory[kind], flush=True)

    w, h = size
    headers = ["variant", "ms median", "ms min", "repeats", "÷ forward", "lower + compile s"]
    headers += ["fusions"]
    rows = []
    for label, _, _ in cases:
        comp = compile_rows.get(label)
        ref = {"disk": "disk forward", "NumPy": "NumPy forward"}.get(label.split()[0], "forward")
        rows.append(
            [
                label,
                f"{1e3 * med[label]:.2f}",
                f"{1e3 * low[label]:.2f}",
                len(times[label]),
                f"{med[label] / med[ref]:.1f}",
                f"{comp['seconds']:.2f}" if comp else "",
                comp["fusions"] if comp else "",
            ]
        )
    ratio_fwd = med["Aδ vjp"] / med["forward"]
    ratio_jax = med["Aδ vjp"] / med["jax.grad"]
    ratio_rows = [
        ["Aδ vjp / forward", f"{ratio_fwd:.1f}", f"<= {GOAL_FORWARD:g}", yes(ratio_fwd <= 4)],
        ["Aδ vjp / jax.grad", f"{ratio_jax:.1f}", f"<= {GOAL_JAX:g}", yes(ratio_jax <= 2)],
        ["AD vjp / forward", f"{med['AD vjp'] / med['forward']:.1f}", "", ""],
        ["jax.grad / forward", f"{med['jax.grad'] / med['forward']:.1f}", "", ""],
        [
            f"Aδ vjp ({n} params) / disk Aδ vjp ({n_disk} params)",
            f"{med['Aδ vjp'] / med['disk Aδ vjp']:.1f}",
            f"parameter ratio {n / n_disk:.1f}",
            "",
        ],
        [
            "disk Aδ vjp / disk forward",
            f"{med['disk Aδ vjp'] / med['disk forward']:.1f}",
            "(compare Aδ vjp / forward)",
            "",
        ],
        [f"FD ({2 * n} renders) / Aδ vjp", f"{med[fd_label] / med['Aδ vjp']:.2f}", "", ""],
        [
            "Aδ vjp, dense lowering / Aδ vjp (sparse)",
            f"{med['Aδ vjp, dense lowering'] / med['Aδ vjp']:.1f}",
            "(the same graph, every sample in full)",
            "",
        ],
        [
            "forward (rings) / disk forward",
            f"{med['forward'] / med['disk forward']:.1f}",
            "",
            "",
        ],
        [
            "NumPy Aδ vjp / NumPy forward",
            f"{med['NumPy Aδ vjp'] / med['NumPy forward']:.1f}",
            "(same graphs, reference backend)",
            "",
        ],
        [
            "JAX Aδ vjp / NumPy Aδ vjp",
            f"{med['Aδ vjp'] / med['NumPy Aδ vjp']:.2f}",
            "(> 1: the JAX lowering is slower)",
            "",
        ],
    ]
    ratio_headers = ["ratio (of medians)", "value", "goal / reference", "met"]
    compile_headers = ["compiled", "graph nodes", "lower + compile s", "RSS peak above (MB)"]
    compile_headers += ["HLO instructions: lowered → optimised", "serialised executable (MB)"]
    compile_table = []
    for label, _, kind in plan:
        c = compile_rows[label]
        if label.startswith("disk"):
            count = len(compile_graph(disk, None if kind == "forward" else kind).nodes)
        else:
            count = nodes.get(kind, nodes["forward"])
        peak = f"{c['peak_mb']:.0f}" if c["peak_mb"] is not None else "n/a"
        exe_mb = f"{c['exe_mb']:.1f}" if "exe_mb" in c else ""
        hlo = f"{c['hlo'][0]:,} → {c['hlo'][1]:,}"
        compile_table.append([label, count, f"{c['seconds']:.2f}", peak, hlo, exe_mb])
    mem_headers = ["one call, own subprocess", "RSS before (MB)", "peak (MB)", "peak − before"]
    mem_headers += ["outputs (MB)", "call s", "executable load s"]
    mem_rows = []
    for kind, r in memory.items():
        label = {"forward": "forward", "adelta": "Aδ vjp", "ad": "AD vjp"}[kind]
        if "failed" in r:
            mem_rows.append([label, "failed: " + r["failed"], "", "", "", "", ""])
            continue
        mem_rows.append(
            [
                label,
                f"{r['rss_before_mb']:.0f}",
                f"{r['peak_mb']:.0f}",
                f"{r['delta_mb']:.0f}",
                f"{r['output_mb']:.1f}",
                f"{r['call_s']:.2f}",
                f"{r['load_s']:.2f}",
            ]
        )
    print()
    print(common.text_table(headers, rows))
    print()
    print(common.text_table(ratio_headers, ratio_rows))
    print()
    print(common.text_table(compile_headers, compile_table))
    if mem_rows:
        print()
        print(common.text_table(mem_headers, mem_rows))
    res = "native" if size == NATIVE else f"{NATIVE[0] // w}x coarser than 960x640"
    summary = (
        f"At {w}x{h} ({res}): Aδ vjp / forward = {ratio_fwd:.1f} "
        f"({'meets' if ratio_fwd <= GOAL_FORWARD else 'misses'} the <= {GOAL_FORWARD:g} goal); "
        f"Aδ vjp / jax.grad = {ratio_jax:.1f} "
        f"({'meets' if ratio_jax <= GOAL_JAX else 'misses'} the <= {GOAL_JAX:g} goal); "
        f"FD ({2 * n} renders) / Aδ vjp = {med[fd_label] / med['Aδ vjp']:.2f}. "
        f"Lower + XLA compile: forward {compile_rows['forward']['seconds']:.1f} s, Aδ vjp "
        f"{compile_rows['Aδ vjp']['seconds']:.1f} s (HLO instructions "
        f"{compile_rows['Aδ vjp']['hlo'][0]:,} lowered, {compile_rows['Aδ vjp']['hlo'][1]:,} "
        "after XLA's optimisation)."
    )
    summary += (
        f" The NumPy reference backend runs the same Aδ graph in "
        f"{med['NumPy Aδ vjp']:.3g} s ({med['NumPy Aδ vjp'] / med['NumPy forward']:.0f}x its "
        f"own forward; JAX / NumPy = {med['Aδ vjp'] / med['NumPy Aδ vjp']:.1f})."
    )
    if "adelta" in memory and "failed" not in memory["adelta"]:
        summary += f" Aδ vjp peak memory above its inputs: {memory['adelta']['delta_mb']:.0f} MB."
    print(f"\ncheck: {check}\n{summary}")
    if args.write_results:
        command = "python benchmarks/gradient_cost.py"
        command += " --quick" if args.quick else ("" if size == NATIVE else f" --size {w} {h}")
        checks = "; ".join(f"{name} {v:.2g}" for name, v in check.items())
        body = "\n\n".join(
            [
                f"`{command}` — olympic_rings ({n} parameter components) at {w}x{h}, "
                f"CPU JAX, AOT-compiled, round-robin after 1 warm-up call; medians of "
                f"{slow_repeats} (dense Aδ, FD, NumPy) / {fast_repeats} (others) repeats.",
                f"Machine: {machine}. Source: {source}.",
                common.markdown_table(headers, rows),
                common.markdown_table(ratio_headers, ratio_rows),
                common.markdown_table(compile_headers, compile_table),
                common.markdown_table(mem_headers, mem_rows) if mem_rows else "",
                f"Check (colour gradients are continuous, so all methods must agree there; "
                f"AD sees nothing of the Dirac components; rings 5-9 are off-image): {checks}.",
                f"Result: {summary}",
            ]
        )
        name = "gradient_cost" if size == NATIVE else f"gradient_cost_{w}x{h}"
        common.update_section(name, body)
    return 0


def yes(flag: bool) -> str:
    return "yes" if flag else "no"


if __name__ == "__main__":
    sys.exit(main())
