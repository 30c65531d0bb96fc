"""The `dirax import` command: a Shadertoy-style GLSL shader -> a readable dirax program (.py).

Part of the command line (`dirax.cli.main` registers `add_parser`). The translation is
`dirax.glsl.glsl_to_python`; before the file is written, the program it defines is traced
once, so a file that is written loads (`dirax fit X.py`, `dirax render X.py`, ...).
"""

from __future__ import annotations

import sys
from pathlib import Path

from dirax.cli.args import optional_size
from dirax.cli.output import check_output_folder, write_text
from dirax.errors import DiraxError, GlslImportError


def _output_path(text: str | None, source: Path) -> Path | None:
    if text == "-":
        return None
    path = Path(text) if text else source.with_suffix(".py")
    if path.suffix != ".py":
        raise DiraxError(
            f"-o: dirax import writes a Python program; give a path ending in .py (or - for "
            f"stdout), got {text!r}"
        )
    if path.resolve() == source.resolve():
        raise DiraxError(f"-o: {path} is the shader itself; pick another name")
    check_output_folder(path)
    return path


def cmd_import(args, out) -> int:
    from dirax.glsl import glsl_to_python, run_python

    source = Path(args.shader)
    if not source.is_file():
        raise GlslImportError(f"cannot import {args.shader!r}: the file does not exist")
    path = _output_path(args.output, source)
    try:
        text = source.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise GlslImportError(f"cannot read {str(source)!r}: {error}") from None
    params = [p.strip() for p in (args.params or "").split(",") if p.strip()]
    code = glsl_to_python(text, params, optional_size(args.size), source.stem, str(source))
    program = run_python(code, source.stem, str(source))
    if path is None:
        sys.stdout.write(code)
        return 0
    write_text(path, code)
    names = ", ".join(p.name for p in program.params) or "none"
    print(f"wrote {path} (program {program.name}; parameters: {names})", file=out)
    return 0


def add_parser(sub) -> None:
    """Register `dirax import` on an argparse subparsers object."""
    p = sub.add_parser(
        "import",
        help="translate a Shadertoy-style GLSL shader into a dirax program (.py)",
        description="Write SHADER.glsl (void mainImage(out vec4 fragColor, in vec2 fragCoord)) "
        "as a Python dirax program, one statement per GLSL statement with the GLSL line in a "
        "comment. Parameters are the uniforms, the consts/#defines whose line ends in "
        "`// dirax: param LO HI`, and those --params names. A .glsl file is also accepted "
        "directly wherever a SHADER is (dirax fit heart.glsl ...). See docs/glsl.md.",
    )
    p.add_argument("shader", metavar="SHADER.glsl", help="the GLSL fragment shader")
    p.add_argument("-o", "--output", help="the .py file to write (default: SHADER.py; - stdout)")
    p.add_argument(
        "--params",
        metavar="NAME,...",
        help="consts or #defines to make parameters (ranges: the annotation, else value +- "
        "max(|value|, 1))",
    )
    p.add_argument("--size", help="the layout WxH (iResolution; default: the file's, else 256x256)")
    p.set_defaults(run=cmd_import)
