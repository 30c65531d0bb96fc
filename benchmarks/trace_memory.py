"""Peak memory of consuming a large program trace block by block (`dx.trace(...).render_blocks`).

Goal (issue 20): traces of large programs at large sizes are never materialised whole when
they do not fit. The program is a 30-iteration Mandelbrot written as a Python loop (all
iterations logged, `target=None`: every reduced channel). Each case runs in its own
subprocess and reports its peak resident set size (`getrusage(RUSAGE_SELF).ru_maxrss`):

  baseline   imports dirax and JAX, traces the program and renders a 16x16 trace (compiles)
  blocks     consumes the SIZE x SIZE trace through `render_blocks(max_bytes=BUDGET)`,
             keeping a per-channel running mean only

"whole trace" is what `render` would need for the output alone (N x H x W x 4 bytes).

    python benchmarks/trace_memory.py            # 1024x1024, budget 256 MiB
    python benchmarks/trace_memory.py --quick    # 512x512, budget 64 MiB
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time

import common

ITERATIONS = 30


def build():
    import dirax as dx

    @dx.program(params={"cx": dx.param(-0.6, lo=-2, hi=2), "zoom": dx.param(3.0, lo=0, hi=8)})
    def mandel(x, y, p):
        c_re = (x / 1024.0 - 0.5) * p.zoom + p.cx
        c_im = (y / 1024.0 - 0.5) * p.zoom
        zx, zy, n = c_re, c_im, 0.0 * x
        for _ in range(ITERATIONS):
            zx2, zy2 = zx * zx, zy * zy
            done = zx2 + zy2 > 4.0
            zx, zy = (
                dx.select(done, zx, zx2 - zy2 + c_re),
                dx.select(done, zy, 2.0 * zx * zy + c_im),
            )
            n = n + dx.select(done, 0.0, 1.0)
        v = n / ITERATIONS
        return dx.vec3(v, v * v, dx.sin(zx))

    return dx.trace(mandel, target=None)


def child(kind: str, size: int, budget: int) -> dict:
    import numpy as np

    tr = build()
    tr.render(16, 16, whiten=False)
    out = {"channels": len(tr), "whole_mb": tr.bytes_needed(size, size) / 2**20}
    if kind == "blocks":
        start, total, blocks = time.perf_counter(), np.zeros(len(tr)), 0
        for _, block in tr.render_blocks(size, size, whiten=False, max_bytes=budget):
            total += block.reshape(-1, len(tr)).sum(axis=0, dtype=np.float64)
            blocks += 1
        out.update(blocks=blocks, seconds=time.perf_counter() - start)
        out["finite"] = bool(np.isfinite(total).all())
    out["peak_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return out


def run_child(kind: str, size: int, budget: int) -> dict:
    cmd = [sys.executable, __file__, "--child", kind, "--size", str(size), "--budget", str(budget)]
    done = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--size", type=int)
    parser.add_argument("--budget", type=int)
    parser.add_argument("--child")
    args = parser.parse_args()
    size = args.size or (512 if args.quick else 1024)
    budget = args.budget or (64 if args.quick else 256) * 2**20
    if args.child:
        print(json.dumps(child(args.child, size, budget)))
        return
    base, blocks = run_child("baseline", size, budget), run_child("blocks", size, budget)
    print(common.machine_line())
    rows = [
        ["baseline", base["channels"], f"{base['whole_mb']:.0f}", "-", f"{base['peak_mb']:.0f}"],
        [
            f"blocks ({blocks['blocks']}, {blocks['seconds']:.1f} s)",
            blocks["channels"],
            f"{blocks['whole_mb']:.0f}",
            f"{budget / 2**20:.0f}",
            f"{blocks['peak_mb']:.0f}",
        ],
    ]
    headers = ["case", "channels", "whole trace MB", "budget MB", "peak RSS MB"]
    print(common.text_table(headers, rows))
    print(
        f"above baseline: {blocks['peak_mb'] - base['peak_mb']:.0f} MB; finite: {blocks['finite']}"
    )


if __name__ == "__main__":
    main()
