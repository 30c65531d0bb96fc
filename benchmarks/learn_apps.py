"""Tier B checks B2 and B6 of spec ch. 6 §12, and one post-processing run (§8.3).

    b2    simplified mandelbrot (10 of 20 iterations as input, the 20-iteration reference as
          target): trace − RGB at equal weights >= +0.5 dB PSNR on every seed (hard).
    post  `learn postprocess` with one filter: trace against RGB on the filtered reference.
    b6    the full-trace mandelbrot denoiser's importance Θ (Eq. 6.5), then Oracle, Uniform
          and Opponent subsets at 𝒯/4 and 𝒯/8 trained side by side with RGB: the soft check
          Oracle >= Uniform >= Opponent (PSNR), the hard check Uniform at 𝒯/8 beats RGB.

Each writes OUT/<check>.json; runs go to OUT/<check>/seed_K and resume from a checkpoint.

    PYTHONPATH=src nice -n 10 python benchmarks/learn_apps.py b2 --steps 200 --size 16 \
        --seeds 0 1 2 --out out/bench_learn_apps

The spec's scale (64-px tiles, 256 spp, 3000 steps) takes hours on 2 CPU cores; pass smaller
values and say which in the results.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from learn_denoise import verdict

from dirax.learn import task as shared
from dirax.learn.denoise import DenoiseConfig, make_task
from dirax.learn.importance import RULES, feature_importance, subset
from dirax.learn.network import WIDTH, matched_width
from dirax.learn.postprocess import PostprocessConfig, learn_postprocess
from dirax.learn.simplify import SimplifyConfig, learn_simplify
from dirax.loader import load_program


def loop_settings(args, seed: int, out: Path) -> dict:
    return {
        "steps": args.steps,
        "size": args.size,
        "seed": seed,
        "batch": args.batch,
        "spp": args.spp,
        "train_tiles": args.train_tiles,
        "val_tiles": args.val_tiles,
        "test_tiles": args.test_tiles,
        "eval_every": max(1, args.steps // 10),
        "resume": (out / "checkpoint.npz").exists(),
    }


def row(seed: int, summary: dict, seconds: float) -> dict:
    trace, rgb = summary["trace"], summary["rgb"]
    return {
        "seed": seed,
        "seconds": seconds,
        "input": summary["input"],
        "rgb": rgb,
        "trace": trace,
        "delta_psnr": trace["psnr"] - rgb["psnr"],
        "mse_ratio": 10 ** (-(trace["psnr"] - rgb["psnr"]) / 10),
    }


def run_seeds(args, check: str, learn) -> dict:
    """`learn(program, folder, seed)` per seed, the rows and verdict in OUT/<check>.json."""
    program = load_program(args.shader)
    out = Path(args.out)
    rows = []
    for seed in args.seeds:
        t0 = time.time()
        summary = learn(program, out / check / f"seed_{seed}", seed)
        rows.append(row(seed, summary, time.time() - t0))
        r = rows[-1]
        print(
            f"{check} seed {seed}: input {r['input']['psnr']:.2f}  rgb {r['rgb']['psnr']:.2f}  "
            f"trace {r['trace']['psnr']:.2f} dB  Δ {r['delta_psnr']:+.2f} dB "
            f"({r['seconds']:.0f} s)",
            flush=True,
        )
        result = {"settings": vars(args), "seeds": rows, "verdict": verdict(rows)}
        out.mkdir(parents=True, exist_ok=True)
        (out / f"{check}.json").write_text(json.dumps(result, indent=2) + "\n")
    return result


def b2(args) -> dict:
    def learn(program, folder, seed):
        settings = loop_settings(args, seed, folder)
        config = SimplifyConfig(**settings, keep_iterations=args.keep_iterations)
        return learn_simplify(program, folder, config)

    return run_seeds(args, "b2", learn)


def post(args) -> dict:
    def learn(program, folder, seed):
        config = PostprocessConfig(**loop_settings(args, seed, folder), filter=args.filter)
        return learn_postprocess(program, folder, config)

    return run_seeds(args, f"post_{args.filter}", learn)


def _subset_models(task: shared.Task, theta, divisors) -> dict[str, shared.ModelSpec]:
    """Full trace, RGB matched to it, and each rule's subset at 𝒯/d for each divisor d."""
    layout = task.layout
    count = layout.feature_channels
    n_full = layout.inputs("trace")
    models = {
        "trace": shared.ModelSpec(tuple(range(count)), WIDTH),
        "rgb": shared.ModelSpec(layout.rgb, matched_width(n_full, layout.inputs("rgb"))),
    }
    for d in divisors:
        budget = len(subset(theta[:count], "uniform", max(3, round(count / d))))
        for rule in RULES:
            models[f"{rule}_{d}"] = shared.ModelSpec(subset(theta[:count], rule, budget), WIDTH)
    return models


def b6(args) -> dict:
    """Θ from a full-trace denoiser, then the subsets trained side by side."""
    program = load_program(args.shader)
    out = Path(args.out) / "b6"
    seed = args.seeds[0]
    full = out / "full"
    config = DenoiseConfig(**{**loop_settings(args, seed, full), "target": None})
    task = make_task(program, config, full)
    t0 = time.time()
    session = shared.start(task, full, config)
    shared.train(session)
    shared.best_models(session)
    val = session.splits["val"]
    raw, jitter = session.source.fixed_inputs(val, 0)
    x = shared.model_input(session, "trace", raw, jitter)
    theta = feature_importance(session.runs["trace"].model, x, val.reference)
    names = task.layout.descriptions
    ranked = sorted(range(len(names)), key=lambda i: -theta[i])
    top = [names[i] for i in ranked[: max(1, len(names) // 10)]]
    print(f"b6: full trace {len(names)} channels, Θ top 10 %:", *top[:10], sep="\n  ")
    subsets_dir = out / "subsets"
    config = DenoiseConfig(**{**loop_settings(args, seed, subsets_dir), "target": None})
    subset_task = make_task(program, config, subsets_dir)
    subset_task.models = _subset_models(subset_task, theta, args.divisors)
    summary = shared.learn(subset_task, subsets_dir, config)
    psnr = {name: summary[name]["psnr"] for name in subset_task.models}
    checks = {
        f"order_{d}": psnr[f"oracle_{d}"] >= psnr[f"uniform_{d}"] >= psnr[f"opponent_{d}"]
        for d in args.divisors
    }
    last = max(args.divisors)
    result = {
        "settings": vars(args),
        "channels": len(names),
        "theta_top_10_percent": top,
        "psnr": psnr,
        "input_psnr": summary["input"]["psnr"],
        "inputs": {name: summary[name]["inputs"] for name in subset_task.models},
        "soft_oracle_ge_uniform_ge_opponent": checks,
        f"hard_uniform_{last}_beats_rgb": psnr[f"uniform_{last}"] > psnr["rgb"],
        "seconds": time.time() - t0,
    }
    (Path(args.out) / "b6.json").write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps({k: v for k, v in result.items() if k != "theta_top_10_percent"}, indent=2))
    return result


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("check", choices=("b2", "post", "b6"))
    p.add_argument("--shader", default="mandelbrot")
    p.add_argument("--steps", type=int, default=200)
    p.add_argument("--size", type=int, default=16)
    p.add_argument("--batch", type=int, default=4)
    p.add_argument("--spp", type=int, default=32)
    p.add_argument("--train-tiles", type=int, default=32)
    p.add_argument("--val-tiles", type=int, default=4)
    p.add_argument("--test-tiles", type=int, default=8)
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--keep-iterations", type=int, default=10)
    p.add_argument("--filter", default="blur")
    p.add_argument("--divisors", type=int, nargs="+", default=[4, 8])
    p.add_argument("--out", default="out/bench_learn_apps")
    args = p.parse_args()
    result = {"b2": b2, "post": post, "b6": b6}[args.check](args)
    if "verdict" in result:
        print(json.dumps(result["verdict"], indent=2))


if __name__ == "__main__":
    main()
