"""Peak memory of a 4096x4096 render of `olympic_rings` on the JAX and NumPy backends.

Goal: a 4096x4096 render must not need more than about 2 GB. Each case runs in its own
subprocess (so one peak cannot hide another) and reports its own peak resident set size
(`getrusage(RUSAGE_SELF).ru_maxrss`), cross-checked with `/usr/bin/time -v` where present:

  baseline   imports dirax and JAX and creates what a render must hold at the end: the three
             (H, W) float32 channel fields and the (H, W, 3) image stacked from them
  jax        `olympic_rings.render(W, H, backend="jax")` (compile included; tiled by lax.map)
  numpy      `olympic_rings.render(W, H, backend="numpy")` (float32, tiled, reference)

"above baseline" is what the render needs beyond interpreter, libraries and its own output.
Children are capped at --mem-gb of address space so a runaway cannot take the machine down.

    python benchmarks/memory_4096.py                   # 4096x4096
    python benchmarks/memory_4096.py --quick           # 1024x1024
    python benchmarks/memory_4096.py --write-results   # also update RESULTS.md
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import resource
import subprocess
import sys
import time

import common

GOAL_MB = 2048


def child(kind: str, size: int) -> dict:
    import numpy as np

    import dirax  # noqa: F401  (the baseline pays for the imports a render pays for)
    from dirax.backends import jax as jax_backend  # noqa: F401  (imports JAX)
    from dirax.shaders.olympic_rings import olympic_rings

    start = time.perf_counter()
    if kind == "baseline":
        fields = [np.ones((size, size), np.float32) for _ in range(3)]
        image = np.stack(fields, axis=-1)
    else:
        image = olympic_rings.render(size, size, backend=kind)
    elapsed = time.perf_counter() - start
    return {
        "max_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "seconds": elapsed,
        "shape": list(image.shape),
        "checksum": float(np.sum(image, dtype=np.float64)),
    }


def run_child(kind: str, size: int, mem_gb: float) -> dict:
    command = [sys.executable, __file__, "--child", kind, "--size", str(size)]
    command += ["--mem-gb", str(mem_gb)]
    timer = "/usr/bin/time"
    use_timer = os.access(timer, os.X_OK)
    if use_timer:
        command = [timer, "-v", *command]
    done = subprocess.run(command, capture_output=True, text=True)
    lines = [ln for ln in done.stdout.splitlines() if ln.startswith("{")]
    if done.returncode != 0 or not lines:
        tail = done.stderr.strip().splitlines()[-3:]
        return {"failed": f"exit {done.returncode}: {' | '.join(tail)}"}
    out = json.loads(lines[-1])
    match = re.search(r"Maximum resident set size \(kbytes\): (\d+)", done.stderr)
    out["time_v_mb"] = int(match.group(1)) / 1024 if match else None
    return out


def tile_rows(size: int) -> list[list[object]]:
    from dirax.backends import jax as jax_backend
    from dirax.backends import numpy_ref
    from dirax.backends.grid import plan_tile_shape

    rows = []
    for name, module in (("jax", jax_backend), ("numpy", numpy_ref)):
        samples = module.DEFAULT_TILE_SAMPLES
        tile = plan_tile_shape((size, size), samples)
        count = math.prod(math.ceil(size / t) for t in tile)
        rows.append([name, f"{samples:,} (2^{int(math.log2(samples))})", f"{tile}", count])
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--size", type=int, default=4096, help="width = height in pixels")
    parser.add_argument("--mem-gb", type=float, default=8.0, help="address-space cap per child")
    parser.add_argument("--quick", action="store_true", help="smoke run: 1024x1024")
    parser.add_argument("--write-results", action="store_true", help="update RESULTS.md")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        common.cap_address_space(args.mem_gb)
        print(json.dumps(child(args.child, args.size)))
        return 0
    if args.quick:
        args.size = 1024
    n = args.size
    machine = common.machine_line()
    print(machine)

    results = {}
    for kind in ("baseline", "jax", "numpy"):
        print(f"child {kind} ...", flush=True)
        results[kind] = run_child(kind, n, args.mem_gb)
        print("  ", results[kind], flush=True)
    if "failed" in results["baseline"]:
        print("the baseline child failed", file=sys.stderr)
        return 1
    base = results["baseline"]["max_rss_mb"]
    output_mb = 4 * n * n * 3 * 2 / 2**20  # three fields + the stacked image, float32

    headers = [
        "child",
        "peak RSS (MB)",
        "/usr/bin/time -v (MB)",
        "above baseline (MB)",
        "peak ÷ baseline",
        "seconds",
    ]
    rows = []
    for kind, r in results.items():
        if "failed" in r:
            rows.append([kind, "failed: " + r["failed"], "", "", "", ""])
            continue
        peak = r["max_rss_mb"]
        timed_v = f"{r['time_v_mb']:.0f}" if r.get("time_v_mb") else "n/a"
        rows.append(
            [
                kind,
                f"{peak:.0f}",
                timed_v,
                f"{peak - base:.0f}",
                f"{peak / base:.2f}",
                f"{r['seconds']:.2f}",
            ]
        )
    print()
    print(common.text_table(headers, rows))
    tile_headers = ["backend", "DEFAULT_TILE_SAMPLES", f"tile shape at {n}x{n}", "tiles"]
    tiles = tile_rows(n)
    print()
    print(common.text_table(tile_headers, tiles))

    checks = [r["checksum"] for k, r in results.items() if k != "baseline" and "failed" not in r]
    agree = len(checks) == 2 and abs(checks[0] - checks[1]) <= 1e-6 * abs(checks[1]) + 1e-3

    def verdict(kind):
        r = results[kind]
        if "failed" in r:
            return f"{kind} failed"
        peak = r["max_rss_mb"]
        ok = "within" if peak <= GOAL_MB else "over"
        return f"{kind} peaks at {peak:.0f} MB ({ok} the ~{GOAL_MB} MB goal)"

    summary = (
        f"At {n}x{n}, {verdict('jax')} and {verdict('numpy')}; the baseline (imports + "
        f"{output_mb:.0f} MB of output arrays) is {base:.0f} MB. "
        f"JAX and NumPy images {'agree' if agree else 'DO NOT agree'} (checksums)."
    )
    print(f"\n{summary}")

    if args.write_results:
        command = "python benchmarks/memory_4096.py" + (" --quick" if args.quick else "")
        body = "\n\n".join(
            [
                f"`{command}` — {n}x{n}, one subprocess per row, peak RSS as reported by "
                "the child (getrusage) and by /usr/bin/time -v.",
                f"Machine: {machine}.",
                common.markdown_table(headers, rows),
                common.markdown_table(tile_headers, tiles),
                f"Result: {summary}",
            ]
        )
        common.update_section("memory_4096", body)
    return 0


if __name__ == "__main__":
    sys.exit(main())
