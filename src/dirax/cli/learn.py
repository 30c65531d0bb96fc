"""The `dirax learn` command: `dirax learn denoise SHADER`, argument parsing and printing only.

Part of the command line (`dirax.cli.main` registers `add_parser`); the work is done by
`dirax.learn.denoise.learn_denoise` (ch. 6 §6.5.1: the trace model against the RGB and RGBx
baselines at equal weights). Progress goes to stderr through tqdm; the scores and the files
written to stdout.
"""

from __future__ import annotations

import sys
from pathlib import Path

from dirax.cli.args import SHADER_HELP, check_seed
from dirax.loader import load_program
from dirax.optimize import rundir


def _progress(total: int, start: int):
    from tqdm import tqdm

    bar = tqdm(total=total, initial=start, desc="learn", unit="step", file=sys.stderr)

    def update(step: int, losses: dict) -> None:
        bar.n = step
        bar.set_postfix({k: f"{v:.4f}" for k, v in losses.items()}, refresh=False)
        bar.refresh()
        if step >= total:
            bar.close()

    return update


def cmd_denoise(args, out) -> int:
    from dirax.learn.denoise import DenoiseConfig, learn_denoise

    check_seed(args.seed)
    program = load_program(args.shader)
    folder = Path(args.out or f"out/{program.name}_denoise")
    config = DenoiseConfig(
        steps=args.steps,
        size=args.size,
        seed=args.seed,
        batch=args.batch,
        spp=args.spp,
        train_tiles=args.train_tiles,
        val_tiles=args.val_tiles,
        test_tiles=args.test_tiles,
        eval_every=args.eval_every or max(1, args.steps // 20),
        features=args.features,
        target=args.target,
        resume=args.resume,
    )
    config.check()  # bad settings are refused before the folder is claimed (or made)
    # checked before any rendering or compiling: a folder holding another run, a file, no
    # write access; with --force the old run goes only once this one writes its first file
    with rundir.claim(folder, "learn", force=args.force, resume=bool(args.resume)):
        summary = learn_denoise(program, folder, config, _progress(args.steps, 0))
    for name in ("input", "rgb", "rgbx", "trace"):
        entry = summary[name]
        extra = f" ({entry['weights']} weights, K={entry['k']})" if "weights" in entry else ""
        same = " = rgb (no auxiliary features)" if entry.get("same_as") else ""
        scored = f"PSNR {entry['psnr']:.2f} dB  SSIM {entry['ssim']:.4f}"
        print(f"{name:6s} {scored}{extra}{same}", file=out)
    for name in ("summary.json", "compare.png", "curves.png", "checkpoint.npz"):
        print(f"wrote {folder / name}", file=out)
    return 0


def add_parser(sub) -> None:
    """Register `dirax learn` (subcommand `denoise`) on an argparse subparsers object."""
    p = sub.add_parser(
        "learn",
        help="learn from a program's trace: denoising against RGB / RGBx baselines",
        description="Train a network on a program's trace (every intermediate value) and the "
        "RGB / RGBx baselines at equal weight counts, side by side (dissertation ch. 6).",
    )
    apps = p.add_subparsers(dest="application", metavar="APPLICATION")
    apps.required = True
    d = apps.add_parser(
        "denoise",
        help="denoise 1-sample-per-pixel renders",
        description="Inputs: 1 sample per pixel with Gaussian jitter (σ 0.3 px); targets: "
        "--spp samples per pixel. Writes summary.json, compare.png (input | RGB | RGBx | "
        "trace | reference), curves.png (validation PSNR), whitening.npz and checkpoint.npz to "
        "--out. A folder that holds an earlier run is refused (--resume continues a learn run, "
        "--force replaces it).",
    )
    d.add_argument("shader", metavar="SHADER", help=SHADER_HELP)
    d.add_argument("--steps", type=int, default=400, help="training steps (default 400)")
    d.add_argument("--size", type=int, default=64, help="output tile side in pixels (default 64)")
    d.add_argument("--seed", type=int, default=0, help="seed of cameras, jitter, weights")
    d.add_argument("--out", help="output folder (default out/SHADER_denoise)")
    d.add_argument("--resume", action="store_true", help="continue the run in --out")
    d.add_argument("--force", action="store_true", help=rundir.FORCE_HELP)
    d.add_argument("--batch", type=int, default=4, help="tiles per step (default 4)")
    d.add_argument("--spp", type=int, default=64, help="reference samples per pixel (default 64)")
    d.add_argument("--train-tiles", type=int, default=64, help="training tiles (default 64)")
    d.add_argument("--val-tiles", type=int, default=8, help="validation tiles (default 8)")
    d.add_argument("--test-tiles", type=int, default=4, help="test tiles (default 4)")
    d.add_argument("--eval-every", type=int, help="steps between validations (default steps/20)")
    d.add_argument(
        "--target", type=int, default=200, help="trace channels after subsampling (default 200)"
    )
    d.add_argument(
        "--features",
        choices=("trace", "program"),
        default="trace",
        help="trace: dx.trace(program) (default); program: its own colour only (a check)",
    )
    d.set_defaults(run=cmd_denoise)
    __import__("dirax.cli.learn_boids", fromlist=["add_parser"]).add_parser(apps)  # learn boids
