"""The `dirax learn` command: `dirax learn denoise|simplify|postprocess SHADER` and `dirax learn
analyze FOLDER`, argument parsing and printing only.

Part of the command line (`dirax.cli.main` registers `add_parser`); the work is done in
`dirax.learn` (ch. 6: `denoise.learn_denoise` §6.5.1, `simplify.learn_simplify` §6.5.2,
`postprocess.learn_postprocess` §6.5.3, each the trace model against the RGB and RGBx baselines
at equal weights; `importance.analyze` §6.6.1). Progress goes to stderr through tqdm; the
scores and the files written to stdout.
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


def _loop_settings(args) -> dict:
    """The TaskConfig fields every image application takes from its flags."""
    return {
        "steps": args.steps,
        "size": args.size,
        "seed": args.seed,
        "batch": args.batch,
        "spp": args.spp,
        "train_tiles": args.train_tiles,
        "val_tiles": args.val_tiles,
        "test_tiles": args.test_tiles,
        "eval_every": args.eval_every or max(1, args.steps // 20),
        "width": args.width,
        "target": args.target,
        "resume": args.resume,
    }


def _print_summary(summary: dict, folder: Path, out) -> None:
    for name in ("input", "rgb", "rgbx", "trace", "oidn", "oidn_aux"):
        entry = summary.get(name)
        if entry is None:  # oidn (denoise only); oidn_aux: no albedo and normal declared
            continue
        if "psnr" not in entry:  # OIDN without pyoidn: its note
            print(f"{name:6s} {entry['note']}", file=out)
            continue
        extra = f" ({entry['weights']} weights, K={entry['k']})" if "weights" in entry else ""
        same = " = rgb (no auxiliary features)" if entry.get("same_as") else ""
        scored = f"PSNR {entry['psnr']:.2f} dB  SSIM {entry['ssim']:.4f}"
        print(f"{name:6s} {scored}{extra}{same}", file=out)
    for name in ("summary.json", "compare.png", "curves.png", "checkpoint.npz"):
        print(f"wrote {folder / name}", file=out)


def _run(args, out, application: str, make_config, learn, check=None) -> int:
    """Check the settings (and the program, with `check`) before the folder is claimed (or
    made), then claim it and learn: a folder holding another run, a file, no write access
    are refused before any rendering or compiling; with --force the old run goes only once
    this one writes its first file."""
    check_seed(args.seed)
    program = load_program(args.shader)
    folder = Path(args.out or f"out/{program.name}_{application}")
    config = make_config(**_loop_settings(args))
    config.check()
    if check is not None:
        check(program, config)
    with rundir.claim(folder, "learn", force=args.force, resume=bool(args.resume)):
        summary = learn(program, folder, config, _progress(args.steps, 0))
    _print_summary(summary, folder, out)
    return 0


def cmd_denoise(args, out) -> int:
    from functools import partial

    from dirax.learn.denoise import DenoiseConfig, learn_denoise

    config = partial(DenoiseConfig, features=args.features)
    return _run(args, out, "denoise", config, learn_denoise)


def cmd_simplify(args, out) -> int:
    from functools import partial

    from dirax.learn.simplify import SimplifyConfig, learn_simplify, simplified_program

    config = partial(SimplifyConfig, keep_iterations=args.keep_iterations)

    def check(program, config):
        simplified_program(program, config.keep_iterations)

    return _run(args, out, "simplify", config, learn_simplify, check)


def cmd_postprocess(args, out) -> int:
    from functools import partial

    from dirax.learn.postprocess import PostprocessConfig, learn_postprocess
    from dirax.learn.simplify import simplified_program

    config = partial(PostprocessConfig, filter=args.filter, keep_iterations=args.keep_iterations)

    def check(program, config):
        if config.keep_iterations is not None:
            simplified_program(program, config.keep_iterations)

    return _run(args, out, "postprocess", config, learn_postprocess, check)


def cmd_analyze(args, out) -> int:
    from dirax.learn.importance import IMPORTANCE_FILE, analyze, run_summary

    folder = Path(args.folder)
    program = load_program(args.shader or run_summary(folder)["run"]["program"])
    result = analyze(folder, program, top=args.top)
    print(
        f"feature importance (Eq. 6.5) of {result['program']}'s trace model on "
        f"{result['examples']} validation tiles; the {args.top} largest:",
        file=out,
    )
    for row in result["top"]:
        print(f"  {row['theta']:.3e}  {row['what']}", file=out)
    print(f"wrote {folder / IMPORTANCE_FILE}", file=out)
    return 0


def _image_app(apps, name: str, help: str, description: str, run):
    """One image application's parser: SHADER and the loop's flags."""
    d = apps.add_parser(name, help=help, description=description)
    d.add_argument("shader", metavar="SHADER", help=SHADER_HELP)
    d.add_argument("--steps", type=int, default=400, help="training steps (default 400)")
    d.add_argument("--size", type=int, default=64, help="output tile side in pixels (default 64)")
    d.add_argument("--seed", type=int, default=0, help="seed of cameras, jitter, weights")
    d.add_argument("--out", help=f"output folder (default out/SHADER_{name})")
    d.add_argument("--resume", action="store_true", help="continue the run in --out")
    d.add_argument("--force", action="store_true", help=rundir.FORCE_HELP)
    d.add_argument("--batch", type=int, default=4, help="tiles per step (default 4)")
    d.add_argument("--spp", type=int, default=64, help="reference samples per pixel (default 64)")
    d.add_argument("--train-tiles", type=int, default=64, help="training tiles (default 64)")
    d.add_argument("--val-tiles", type=int, default=8, help="validation tiles (default 8)")
    d.add_argument("--test-tiles", type=int, default=4, help="test tiles (default 4)")
    d.add_argument("--eval-every", type=int, help="steps between validations (default steps/20)")
    d.add_argument(
        "--width", type=int, default=48, help="network channels (default 48; 24 is faster)"
    )
    d.add_argument(
        "--target", type=int, default=200, help="trace channels after subsampling (default 200)"
    )
    d.set_defaults(run=run)
    return d


FILES = (
    "Writes summary.json, compare.png (input | RGB | RGBx | trace | reference), curves.png "
    "(validation PSNR), whitening.npz and checkpoint.npz to --out. A folder that holds an "
    "earlier run is refused (--resume continues a learn run, --force replaces it)."
)


def add_parser(sub, applications=()) -> None:
    """Register `dirax learn` (denoise, simplify, postprocess, analyze) on an argparse
    subparsers object; `applications`: the `add_parser` of each application kept in a module
    of its own (`learn_boids`), which `cli.main` passes in so command modules stay apart."""
    p = sub.add_parser(
        "learn",
        help="learn from a program's trace: denoising, simplified shaders, post-processing",
        description="Train a network on a program's trace (every intermediate value) and the "
        "RGB / RGBx baselines at equal weight counts, side by side (dissertation ch. 6).",
    )
    apps = p.add_subparsers(dest="application", metavar="APPLICATION")
    apps.required = True
    d = _image_app(
        apps,
        "denoise",
        "denoise 1-sample-per-pixel renders",
        "Inputs: 1 sample per pixel with Gaussian jitter (σ 0.3 px); targets: --spp samples "
        "per pixel. " + FILES,
        cmd_denoise,
    )
    d.add_argument(
        "--features",
        choices=("trace", "program"),
        default="trace",
        help="trace: dx.trace(program) (default); program: its own colour only (a check)",
    )
    _simplify_and_postprocess(apps)
    _analyze(apps)
    for register in applications:
        register(apps)


def _simplify_and_postprocess(apps) -> None:
    s = _image_app(
        apps,
        "simplify",
        "reconstruct the full shader from its loop-perforated version",
        "Inputs: the trace of SHADER with every loop cut to --keep-iterations iterations, at "
        "1 sample per pixel; targets: the full SHADER at --spp samples per pixel (ch. 6 "
        "§6.5.2). " + FILES,
        cmd_simplify,
    )
    s.add_argument(
        "--keep-iterations",
        type=int,
        default=10,
        help="iterations each loop keeps (default 10; mandelbrot's loop has 20)",
    )
    from dirax.learn.filters import FILTERS

    q = _image_app(
        apps,
        "postprocess",
        "learn a post-processing filter of the reference jointly with denoising",
        "Inputs: the trace of SHADER at 1 sample per pixel; targets: --filter applied to "
        "SHADER at --spp samples per pixel (ch. 6 §6.5.3). " + FILES,
        cmd_postprocess,
    )
    q.add_argument(
        "--filter",
        default="blur",
        help="; ".join(f"{n}: {f.description}" for n, f in FILTERS.items()) + " (default blur)",
    )
    q.add_argument(
        "--keep-iterations",
        type=int,
        help="inputs from the loop-perforated SHADER instead (the chapter's Simp Sharpen)",
    )


def _analyze(apps) -> None:
    a = apps.add_parser(
        "analyze",
        help="feature importance (Eq. 6.5) of a finished run's trace model",
        description="Θ of every trace channel of the trace model in FOLDER (its best-"
        "validation parameters) on the run's validation tiles; writes importance.json.",
    )
    a.add_argument("folder", metavar="FOLDER", help="the --out folder of a dirax learn run")
    a.add_argument("--shader", help="the program, when the run's is not a built-in")
    a.add_argument("--top", type=int, default=20, help="channels to list (default 20)")
    a.set_defaults(run=cmd_analyze)
