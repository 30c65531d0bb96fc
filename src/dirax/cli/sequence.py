"""The `dirax fit-sequence` and `dirax animate` commands: argument parsing and printing only.

Part of the command line (`dirax.cli.main` registers both with `add_parser`);
the work is done by `dirax.optimize.sequence.fit_sequence` and `dirax.optimize.animate`.
"""

from __future__ import annotations

from pathlib import Path

from dirax.cli.args import optional_size
from dirax.errors import DiraxError
from dirax.optimize import rundir

SHADERS = ("rope",)  # the families fit-sequence can grow keyframe by keyframe


def cmd_fit_sequence(args, out) -> int:
    from dirax.optimize.sequence import fit_sequence

    if args.shader not in SHADERS:
        raise DiraxError(
            f"fit-sequence grows a rope shader keyframe by keyframe; SHADER must be one of "
            f"{', '.join(SHADERS)}, got {args.shader!r}"
        )
    out_dir = Path(args.out or f"out/{Path(args.targets).name or 'sequence'}")
    with rundir.claim(out_dir, "fit-sequence", force=args.force):
        result = fit_sequence(
            args.targets,
            out=out_dir,
            size=optional_size(args.size),
            restarts=args.restarts,
            iters=args.iters,
            seed=args.seed,
            progress=not args.quiet,
            first_segments=args.first_segments,
            candidates=args.candidates,
            depth_iters=args.depth_iters,
        )
    w, h = result.size
    print(f"{len(result.keyframes)} keyframes at {w}x{h} in {result.wall_seconds:.1f} s", file=out)
    for kf in result.keyframes:
        segments = "+".join(map(str, kf.counts))
        print(
            f"  keyframe {kf.index}: {kf.edit['kind']:<9} {segments:>5} segments, PSNR "
            f"{kf.psnr:.2f} dB ({kf.seconds:.1f} s)",
            file=out,
        )
    d = result.depth_pass
    print(
        f"depth pass: mse {d['mse_before']:.4g} -> {d['mse_after']:.4g}, "
        f"{'kept and passed back' if d['kept'] else 'rejected (the fitted depths stay)'}",
        file=out,
    )
    print(f"wrote {out_dir}/ (sequence.json, strip.png, keyframe_XX/)", file=out)
    return 0


def cmd_animate(args, out) -> int:
    from dirax.optimize.animate import write_gif

    if not args.gif and not args.output:
        raise DiraxError("say what to write: --gif (and -o PATH.gif) or -o PATH.mp4")
    path = Path(args.output or f"{Path(args.sequence).name}.gif")
    if args.gif and path.suffix.lower() != ".gif":
        raise DiraxError(f"--gif writes a .gif file, got -o {path}")
    written = write_gif(
        args.sequence,
        path,
        fps=args.fps,
        frames_per_key=args.frames_per_key,
        size=optional_size(args.size),
    )
    print(f"wrote {written}", file=out)
    return 0


def add_parser(sub) -> None:
    """Register `dirax fit-sequence` and `dirax animate` on an argparse subparsers object."""
    p = sub.add_parser(
        "fit-sequence",
        help="fit a rope shader to animation keyframes, in order",
        description="Fit the rope shader to a folder of keyframes (sorted by name), each "
        "initialised from the previous one: a new rope per new fill colour, else one more "
        "segment (appended or subdivided, chosen by sampled L2); then a depth-only pass at "
        "the last keyframe, passed back to the others. Writes sequence.json, strip.png and "
        "keyframe_XX/{params.json,result.png,compare.png} into --out.",
    )
    p.add_argument("shader", metavar="SHADER", help="the shader family: rope")
    p.add_argument("--targets", required=True, help="folder of keyframe images (PNG, JPEG)")
    p.add_argument("--out", help="output folder (default: out/<targets folder name>)")
    p.add_argument(
        "--size", metavar="WxH", help="fit size (default: the keyframes', at most 240 wide)"
    )
    p.add_argument("--restarts", type=int, default=4, help="restarts per keyframe (default 4)")
    p.add_argument("--iters", type=int, default=300, help="iterations per keyframe (default 300)")
    p.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    p.add_argument(
        "--first-segments", type=int, default=3, help="segments of a new rope (default 3)"
    )
    p.add_argument(
        "--candidates",
        type=int,
        default=64,
        help="segments sampled per rope to decide append or subdivide (default 64)",
    )
    p.add_argument(
        "--depth-iters", type=int, help="iterations of the depth-only pass (default --iters)"
    )
    p.add_argument("--force", action="store_true", help=rundir.FORCE_HELP)
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.set_defaults(run=cmd_fit_sequence)

    a = sub.add_parser(
        "animate",
        help="render a fitted sequence with interpolated in-between frames (GIF, MP4)",
        description="Interpolate the control points of a fit-sequence result between its "
        "keyframes and write the animation as a looping GIF (or MP4 with imageio-ffmpeg).",
    )
    a.add_argument("sequence", metavar="DIR", help="the --out folder of dirax fit-sequence")
    a.add_argument("--gif", action="store_true", help="write a GIF")
    a.add_argument("-o", "--output", help="file to write (default: DIR-name.gif)")
    a.add_argument("--fps", type=float, default=12.0, help="frames per second (default 12)")
    a.add_argument(
        "--frames-per-key",
        type=int,
        default=8,
        help="frames from one keyframe to the next (default 8)",
    )
    a.add_argument("--size", metavar="WxH", help="frame size (default: the fit size)")
    a.set_defaults(run=cmd_animate)


__all__ = ["SHADERS", "add_parser", "cmd_animate", "cmd_fit_sequence"]
