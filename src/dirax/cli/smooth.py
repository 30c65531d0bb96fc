"""The `dirax smooth` command: a search for per-node smoothing rules (antialiasing).

Part of the command line (`dirax.cli.main` registers `add_parser`); the work is done by
`dirax.tune` (the search and its reports). The variant files it writes are read back by
`dirax render --smooth` (`dirax.cli.render.render_program`).
"""

from __future__ import annotations

from pathlib import Path

from dirax.cli.args import check_seed, is_scene, optional_size
from dirax.errors import DiraxError
from dirax.optimize import rundir
from dirax.scenes import GEOMETRIES, PARALLAX


def _check_options(args) -> None:
    """Refuse options that cannot work before the (minutes-long) search starts."""
    if not is_scene(args.shader) and (args.geometry != "plane" or args.parallax != "none"):
        raise DiraxError(
            f"--geometry and --parallax apply to the scenes of dirax.scenes; {args.shader!r} "
            "is not one (it is used as it is)"
        )
    for flag, value in (
        ("--population", args.population),
        ("--generations", args.generations),
        ("--truth-samples", args.truth_samples),
        ("--image-spp", args.image_spp),
        ("--max-ss", args.max_ss),
    ):
        if value < 1:
            raise DiraxError(f"{flag} must be at least 1, got {value}")
    if args.population < 2:
        raise DiraxError(f"--population must be at least 2, got {args.population}")
    check_seed(args.seed)


def cmd_smooth(args, out) -> int:
    from dirax.tune import tune_smoothing
    from dirax.tune.api import SUPERSAMPLING_COUNTS, parse_budget

    budget = parse_budget(args.tune)
    _check_options(args)
    target = args.out or f"out/{args.shader.replace('/', '_')}_smooth"
    with rundir.claim(Path(target), "smooth", force=args.force) as folder:
        result = tune_smoothing(
            args.shader,
            budget=budget,
            geometry=args.geometry,
            parallax=args.parallax,
            seed=args.seed,
            population=args.population,
            generations=args.generations,
            dorn_only=args.dorn_only,
            out=folder,
            size=optional_size(args.size),
            truth_samples=args.truth_samples,
            image_spp=args.image_spp,
            supersampling=tuple(n for n in SUPERSAMPLING_COUNTS if n <= args.max_ss),
            mc_samples=_counts(args.mc_samples),
            progress=not args.quiet,
            harness=args.timer,
        )
    s = result.search
    print(
        f"{result.program.name}: {len(s.archive)} variants in {s.generations} generations "
        f"({s.seconds:.0f} s, stopped by {s.stopped}); {len(result.front)} on the front. "
        f"No AA: RMS error {result.no_aa['error_abs']:.4f}, "
        f"{1e3 * result.no_aa['seconds']:.2f} ms per {result.size[0]}x{result.size[1]} image",
        file=out,
    )
    print("  #  error  time   (both relative to no AA)", file=out)
    for k, m in enumerate(result.front):
        print(f"  {k:02d} {m.error:6.3f} {m.time:7.2f}  variant_{k:02d}.json", file=out)
    for path in result.files.values():
        if not path.name.startswith("variant_"):
            print(f"wrote {path}", file=out)
    return 0


def _counts(text: str) -> tuple[int, ...]:
    from dirax.tune.variants import MC_SAMPLES

    try:
        counts = tuple(int(v) for v in text.split(","))
    except ValueError:
        counts = ()
    if not counts or not set(counts) <= set(MC_SAMPLES):
        raise DiraxError(
            f"--mc-samples: a comma-separated subset of {', '.join(map(str, MC_SAMPLES))}, "
            f"got {text!r}"
        )
    return counts


def add_parser(sub) -> None:
    """Register `dirax smooth` on an argparse subparsers object."""
    p = sub.add_parser(
        "smooth",
        help="tune per-node smoothing rules (antialiasing): a Pareto front of variants",
        description="Genetic search over the smoothing rule of every expression node "
        "(none, dorn, gaussian, mc:n, convolve) for the best trade-offs of error (against a "
        "Gaussian-jittered ground truth) and run time. Writes pareto.png, front.json, "
        "rules.md, strip.png and variant_NN.json (for `dirax render --smooth`) to --out.",
    )
    p.add_argument("shader", metavar="NAME", help="a scene of dirax.scenes, a built-in or file.py")
    p.add_argument("--geometry", choices=GEOMETRIES, default="plane", help="scenes only")
    p.add_argument("--parallax", choices=PARALLAX, default="none", help="scenes only")
    p.add_argument(
        "--tune", default="10m", metavar="BUDGET", help="wall clock, e.g. 90s, 10m, 1h (10m)"
    )
    p.add_argument("--out", metavar="DIR", help="output folder (default out/NAME_smooth)")
    p.add_argument("--seed", type=int, default=2, help="seed of the search (default 2)")
    p.add_argument("--dorn-only", action="store_true", help="search rules {none, dorn} only")
    p.add_argument("--population", type=int, default=40, help="population size (default 40)")
    p.add_argument("--generations", type=int, default=20, help="at most this many (default 20)")
    p.add_argument("--size", metavar="WxH", help="image size (default: the program's own)")
    p.add_argument(
        "--truth-samples", type=int, default=10_000, help="samples per ground-truth point"
    )
    p.add_argument("--image-spp", type=int, default=1000, help="spp of the strip's ground truth")
    p.add_argument("--mc-samples", default="2,4,8,16,32", metavar="N,N", help="MC counts searched")
    p.add_argument("--max-ss", type=int, default=2048, help="largest supersampling n measured")
    p.add_argument(
        "--timer",
        choices=("auto", "gl", "jax"),
        default="auto",
        help="time variants as GLSL shaders on headless GL, or as JAX; auto: GL if present",
    )
    p.add_argument("--force", action="store_true", help=rundir.FORCE_HELP)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=cmd_smooth)


__all__ = ["add_parser", "cmd_smooth"]
