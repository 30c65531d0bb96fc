"""The `dirax export` command: a fit result, a built-in or a shader file as GLSL source.

Part of the command line (`dirax.cli.main` registers `add_parser`); the shader text comes
from `dirax.export`. `dirax.loader.load_source` turns SOURCE into a program and its parameter
values: a fit result folder (params.json, with the components pruned by the fit under
"$removed", and summary.json naming the program), a built-in name, or a shader file. A
fit-sequence folder is exported by `dirax.optimize.animate` (one shader, or a GIF).
"""

from __future__ import annotations

from pathlib import Path

from dirax.backends.glsl_shader import FLAVOURS
from dirax.cli.args import SOURCE_HELP, add_program_argument
from dirax.cli.output import check_output_folder, write_text
from dirax.errors import DiraxError, ParamError
from dirax.loader import load_source

# what a GLSL source file is called: .glsl, and the fragment-shader suffixes editors know
GLSL_SUFFIXES = (".glsl", ".frag", ".fs", ".fsh")


def _output_path(text: str | None, program) -> Path | None:
    if text == "-":
        return None
    path = Path(text or f"{program.name}.glsl")
    if path.suffix.lower() not in GLSL_SUFFIXES:
        # e.g. -o x.png: GLSL source written into an image name is a mistake, not a wish
        raise DiraxError(
            f"-o: dirax export --glsl writes GLSL source; give a path ending in "
            f"{', '.join(GLSL_SUFFIXES)} (or - for stdout), got {text!r}"
        )
    check_output_folder(path)
    return path


def cmd_export(args, out) -> int:
    from dirax.export import export_glsl

    if args.glsl == args.gif:
        raise DiraxError(
            "dirax export: choose one format: --glsl (GLSL source) or --gif (the animation "
            "of a dirax fit-sequence folder)"
        )
    if args.gif:
        return _export_gif(args, out)
    if (Path(args.source) / "sequence.json").is_file():
        return _export_sequence_glsl(args, out)
    program, params, origin = load_source(args.source, args.program, args.params)
    path = _output_path(args.output, program)
    try:
        text = export_glsl(program, params, flavour=args.flavour)
    except ParamError as error:
        raise ParamError(f"{origin}: {error}" if origin else str(error)) from None
    if path is None:
        out.write(text)
        return 0
    write_text(path, text)
    removed = f", without {', '.join(sorted(program.removed))}" if program.removed else ""
    print(f"wrote {path} ({args.flavour} GLSL of {program.name}{removed})", file=out)
    return 0


def _export_sequence_glsl(args, out) -> int:
    """A fit-sequence folder -> one shader animated by iTime (`animate.export_sequence_glsl`)."""
    from dirax.optimize.animate import export_sequence_glsl, load_sequence

    folder = Path(args.source)
    path = _output_path(args.output or f"{folder.name}.glsl", None)
    text = export_sequence_glsl(folder, args.flavour, args.seconds_per_key, args.hold)
    if path is None:
        out.write(text)
        return 0
    write_text(path, text)
    n = len(load_sequence(folder)["keyframes"])
    print(
        f"wrote {path} ({args.flavour} GLSL of {folder}: {n} keyframes, "
        f"{args.seconds_per_key:g} s apart, driven by iTime)",
        file=out,
    )
    return 0


def _export_gif(args, out) -> int:
    """A fit-sequence folder -> a GIF of keyframes and interpolated in-between frames."""
    from dirax.optimize.animate import write_gif

    folder = Path(args.source)
    if not (folder / "sequence.json").is_file():
        raise DiraxError(
            f"--gif exports a `dirax fit-sequence` result; {str(folder)!r} has no sequence.json"
        )
    path = Path(args.output or f"{folder.name}.gif")
    if not path.parent.is_dir():
        raise DiraxError(f"cannot write {str(path)!r}: the folder {str(path.parent)!r} is missing")
    write_gif(folder, path, fps=args.fps, frames_per_key=args.frames_per_key)
    print(f"wrote {path} (animation of {folder})", file=out)
    return 0


def add_parser(sub) -> None:
    """Register `dirax export` on an argparse subparsers object."""
    p = sub.add_parser(
        "export",
        help="export a fit result or a program as GLSL (Shadertoy or GLSL ES 3.0)",
        description="Write SOURCE as GLSL: with --flavour shadertoy (default) a mainImage(...) "
        "to paste into Shadertoy, parameters written in as named constants; with es300 a GLSL "
        "ES 3.0 fragment shader with one uniform per parameter. SOURCE is a fit result folder "
        "(its params.json; components the fit pruned are left out), a built-in name or a "
        "shader file (default parameters, or --params), or a fit-sequence folder (one shader "
        "whose ropes move through the keyframes with iTime). Edit the animate() function at "
        "the top of the output to animate the picture.",
    )
    p.add_argument("source", metavar="SOURCE", help=SOURCE_HELP)
    p.add_argument("--glsl", action="store_true", help="write GLSL source")
    p.add_argument(
        "--gif",
        action="store_true",
        help="write the animation of a fit-sequence folder (keyframes and in-betweens)",
    )
    p.add_argument("--fps", type=float, default=12.0, help="GIF frames per second (default 12)")
    p.add_argument(
        "--frames-per-key",
        type=int,
        default=8,
        help="GIF frames from one keyframe to the next (default 8)",
    )
    p.add_argument(
        "--seconds-per-key",
        type=float,
        default=1.0,
        help="GLSL of a fit-sequence folder: seconds from one keyframe to the next (default 1)",
    )
    p.add_argument(
        "--hold",
        type=float,
        default=1.0,
        help="GLSL of a fit-sequence folder: seconds the last keyframe is held before the "
        "animation loops (default 1)",
    )
    p.add_argument(
        "--flavour",
        choices=FLAVOURS,
        default="shadertoy",
        help="shadertoy: mainImage for shadertoy.com; es300: a GLSL ES 3.0 fragment shader "
        "with uniforms (default: shadertoy)",
    )
    p.add_argument(
        "-o", "--output", metavar="OUT.glsl", help="output file, - for stdout (default: NAME.glsl)"
    )
    add_program_argument(p)
    p.add_argument(
        "--params",
        metavar="FILE.json",
        help="parameter values for a built-in or shader file (default: its defaults)",
    )
    p.set_defaults(run=cmd_export)


__all__ = ["add_parser", "cmd_export"]
