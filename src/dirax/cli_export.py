"""The `dirax export` command: a fit result, a built-in or a shader file as GLSL source.

Part of the command line (`dirax.cli` registers the parser with `add_export_parsers`); the
shader text comes from `dirax.export`. `load_source` turns SOURCE into a program and its
parameter values: a fit result folder (params.json, with the components pruned by the fit
under "$removed", and summary.json naming the program), a built-in name, or a shader file.
"""

from __future__ import annotations

import json
from pathlib import Path

from dirax.backends.glsl_shader import FLAVOURS
from dirax.errors import DiraxError, ParamError, ProgramLoadError
from dirax.loader import load_program
from dirax.optimize.report import REMOVED_KEY
from dirax.shaders import BUILTINS


def _read_params(path: Path) -> dict:
    from dirax.cli import read_params  # dirax.cli imports this module

    return read_params(str(path))


def _is_program_spec(source: str) -> bool:
    head, sep, tail = source.rpartition(":")
    return source in BUILTINS or source.endswith(".py") or (bool(sep) and head.endswith(".py"))


def _fit_program(folder: Path, spec: str | None):
    """The program a fit result folder was fitted with: --program, else summary.json's."""
    if spec is not None:
        return load_program(spec)
    summary = folder / "summary.json"
    if not summary.is_file():
        raise ProgramLoadError(
            f"{summary} does not exist, so the program of this fit is unknown; give it with "
            "--program SHADER (a built-in name or path/to/file.py)"
        )
    try:
        name = json.loads(summary.read_text(encoding="utf-8")).get("program")
    except (json.JSONDecodeError, OSError, UnicodeDecodeError, AttributeError) as error:
        raise ProgramLoadError(
            f"{summary}: cannot read the program name ({error}); give it with --program SHADER"
        ) from None
    if not isinstance(name, str) or not name:
        raise ProgramLoadError(
            f'{summary} has no "program" name; give the program with --program SHADER'
        )
    if name not in BUILTINS:
        raise ProgramLoadError(
            f"{summary} names the program {name!r}, which is not a built-in "
            f"({', '.join(BUILTINS)}); give its file with --program path/to/file.py"
        )
    return load_program(name)


def load_source(source: str, program_spec: str | None = None, params_file: str | None = None):
    """(program, params dict, where the params came from or None) for an export SOURCE."""
    folder = Path(source)
    if folder.is_dir():
        params_path = folder / "params.json"
        if not params_path.is_file():
            raise ParamError(
                f"{folder} has no params.json, so it is not a fit result folder (dirax fit "
                "writes params.json and summary.json into its --out folder)"
            )
        if params_file is not None:
            raise DiraxError("--params: a fit result folder brings its own params.json")
        program = _fit_program(folder, program_spec)
        params = _read_params(params_path)
        origin = str(params_path)
    else:
        if program_spec is not None:
            raise DiraxError(
                "--program names the program of a fit result folder; SOURCE is not one"
            )
        if not _is_program_spec(source):
            raise ProgramLoadError(
                f"the fit result folder {source!r} does not exist, and {source!r} is neither a "
                f"built-in ({', '.join(BUILTINS)}) nor a shader file (path/to/file.py)"
            )
        program = load_program(source)
        params = _read_params(Path(params_file)) if params_file else {}
        origin = params_file
    removed = params.pop(REMOVED_KEY, None)
    if removed is not None:
        if not isinstance(removed, list) or not all(isinstance(r, str) for r in removed):
            raise ParamError(
                f'{origin}: "{REMOVED_KEY}" lists the components a fit pruned, as strings; '
                f"got {removed!r}"
            )
        try:
            program = program.without(removed) if removed else program
        except ParamError as error:
            raise ParamError(f"{origin}: {error}") from None
    return program, params, origin


def _output_path(text: str | None, program) -> Path | None:
    if text == "-":
        return None
    path = Path(text or f"{program.name}.glsl")
    if not path.parent.is_dir():
        raise DiraxError(
            f"cannot write {str(path)!r}: the folder {str(path.parent)!r} does not exist; "
            f"create it first (mkdir -p {path.parent}) or pick another -o path"
        )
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
    _write(path, text)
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
    _write(path, text)
    n = len(load_sequence(folder)["keyframes"])
    print(
        f"wrote {path} ({args.flavour} GLSL of {folder}: {n} keyframes, "
        f"{args.seconds_per_key:g} s apart, driven by iTime)",
        file=out,
    )
    return 0


def _write(path: Path, text: str) -> None:
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as error:
        raise DiraxError(f"cannot write {str(path)!r}: {error}") from None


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


def add_export_parsers(sub) -> None:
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
    p.add_argument(
        "source",
        metavar="SOURCE",
        help="a fit result folder (dirax fit --out), a built-in name or path/to/file.py[:NAME]",
    )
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
    p.add_argument(
        "--program",
        metavar="SHADER",
        help="the program of a fit result folder, when summary.json does not name a built-in",
    )
    p.add_argument(
        "--params",
        metavar="FILE.json",
        help="parameter values for a built-in or shader file (default: its defaults)",
    )
    p.set_defaults(run=cmd_export)
