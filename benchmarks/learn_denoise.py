"""Tier B check B1 of spec ch. 6 §12: on mandelbrot denoising, the trace model beats the RGB
baseline at equal weight counts by >= 0.5 dB PSNR on every seed.

Runs `dirax.learn.denoise.learn_denoise` once per seed (each into OUT/seed_K) and writes
OUT/b1.json: per seed the test PSNR / SSIM of input, rgb, rgbx, trace and Intel Open Image
Denoise (pretrained, RGB only and RGB + albedo + normal where the shader declares them), ΔPSNR
trace − rgb, the MSE ratio, and whether the hard thresholds hold (ΔPSNR >= 0.5 dB on every
seed and on average, MSE ratio <= 0.90, SSIM_trace >= SSIM_rgb, both models >= 3 dB over the
1-SPP input). `--shader gear` (or trippy_heart) runs the same comparison on another shader.

    PYTHONPATH=src python benchmarks/learn_denoise.py --steps 600 --size 32 --seeds 0 1 2 \
        --out out/bench_learn_denoise

The spec's scale (64x64 tiles, 256 spp, 200 tiles, 3000 steps, 3 seeds) takes hours on 2 CPU
cores; pass smaller values and say which in the results.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from dirax.learn.denoise import DenoiseConfig, learn_denoise
from dirax.learn.train import LEARNING_RATE
from dirax.loader import load_program


def one_seed(program, out: Path, args, seed: int) -> dict:
    config = DenoiseConfig(
        steps=args.steps,
        size=args.size,
        seed=seed,
        batch=args.batch,
        spp=args.spp,
        train_tiles=args.train_tiles,
        val_tiles=args.val_tiles,
        test_tiles=args.test_tiles,
        eval_every=max(1, args.steps // 10),
        learning_rate=args.learning_rate,
        width=args.width,
        target=args.target,
        resume=(out / "checkpoint.npz").exists(),
    )
    t0 = time.time()
    summary = learn_denoise(program, out, config)
    trace, rgb, noisy = summary["trace"], summary["rgb"], summary["input"]
    return {
        "seed": seed,
        "seconds": time.time() - t0,
        "input": noisy,
        "rgb": rgb,
        "rgbx": summary["rgbx"],
        "trace": trace,
        **{k: summary[k] for k in ("oidn", "oidn_aux") if k in summary},
        "delta_psnr": trace["psnr"] - rgb["psnr"],
        "mse_ratio": 10 ** (-(trace["psnr"] - rgb["psnr"]) / 10),
    }


def verdict(rows: list[dict]) -> dict:
    deltas = [r["delta_psnr"] for r in rows]
    return {
        "mean_delta_psnr": float(np.mean(deltas)),
        "every_seed_wins": all(d > 0 for d in deltas),
        "hard_mean_delta_ge_0.5": float(np.mean(deltas)) >= 0.5,
        "hard_every_seed_ge_0.5": all(d >= 0.5 for d in deltas),
        "hard_mse_ratio_le_0.9": all(r["mse_ratio"] <= 0.9 for r in rows),
        "hard_ssim_trace_ge_rgb": all(r["trace"]["ssim"] >= r["rgb"]["ssim"] for r in rows),
        "sanity_both_3db_over_input": all(
            min(r["trace"]["psnr"], r["rgb"]["psnr"]) - r["input"]["psnr"] >= 3.0 for r in rows
        ),
        "trace_beats_rgbx_every_seed": all(r["trace"]["psnr"] > r["rgbx"]["psnr"] for r in rows),
        **{
            f"trace_beats_{peer}_every_seed": all(
                r["trace"]["psnr"] > r[peer]["psnr"] for r in rows
            )
            for peer in ("oidn", "oidn_aux")
            if all("psnr" in r.get(peer, {}) for r in rows)
        },
    }


def combine(folders: list[str], out: Path) -> None:
    """One b1.json from runs of one seed each (run side by side, as separate processes)."""
    parts = [json.loads((Path(f) / "b1.json").read_text()) for f in folders]
    rows = [row for part in parts for row in part["seeds"]]
    result = {"settings": [p["settings"] for p in parts], "seeds": rows, "verdict": verdict(rows)}
    out.mkdir(parents=True, exist_ok=True)
    (out / "b1.json").write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result["verdict"], indent=2))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--shader", default="mandelbrot")
    p.add_argument("--steps", type=int, default=600)
    p.add_argument("--size", type=int, default=32)
    p.add_argument("--batch", type=int, default=4)
    p.add_argument("--spp", type=int, default=64)
    p.add_argument("--train-tiles", type=int, default=64)
    p.add_argument("--val-tiles", type=int, default=8)
    p.add_argument("--test-tiles", type=int, default=8)
    p.add_argument("--learning-rate", type=float, default=LEARNING_RATE)
    p.add_argument("--width", type=int, default=48, help="trunk channels (spec: 24 saves time)")
    p.add_argument("--target", type=int, default=200, help="trace channels after subsampling")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--out", default="out/bench_learn_denoise")
    p.add_argument(
        "--combine",
        nargs="+",
        metavar="DIR",
        help="only merge the b1.json of runs made apart (one seed each) into OUT/b1.json",
    )
    args = p.parse_args()
    if args.combine:
        combine(args.combine, Path(args.out))
        return
    program = load_program(args.shader)
    out = Path(args.out)
    rows = []
    for seed in args.seeds:
        rows.append(one_seed(program, out / f"seed_{seed}", args, seed))
        result = {"settings": vars(args), "seeds": rows, "verdict": verdict(rows)}
        out.mkdir(parents=True, exist_ok=True)
        (out / "b1.json").write_text(json.dumps(result, indent=2) + "\n")
        r = rows[-1]
        shown = [k for k in ("rgbx", "oidn", "oidn_aux") if "psnr" in r.get(k, {})]
        peers = "".join(f"  {k} {r[k]['psnr']:.2f}" for k in shown)
        print(
            f"seed {seed}: input {r['input']['psnr']:.2f}  rgb {r['rgb']['psnr']:.2f}{peers}  "
            f"trace {r['trace']['psnr']:.2f} dB  Δ {r['delta_psnr']:+.2f} dB  "
            f"({r['seconds']:.0f} s)",
            flush=True,
        )
    print(json.dumps(verdict(rows), indent=2))


if __name__ == "__main__":
    main()
