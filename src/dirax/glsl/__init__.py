"""Importing Shadertoy-style GLSL fragment shaders as dirax programs (`dx.from_glsl`).

Apps layer, above the DSL: `translate.py` walks the tree-sitter tree of the shader and writes
the Python source of a program (`dirax import` saves it), and `from_glsl` runs that source,
whose calls to the DSL trace the same IR a hand-written program would. See docs/glsl.md.
"""

from __future__ import annotations

import linecache
import os
from pathlib import Path
from types import ModuleType

from dirax.errors import DiraxError, GlslImportError
from dirax.program import Program

__all__ = ["from_glsl", "glsl_to_python", "load_glsl"]


def glsl_to_python(
    source: str, params=(), size=None, name: str = "shader", filename="<glsl>"
) -> str:
    """The Python source of the dirax program that `source` (GLSL) is; GlslImportError lists
    every construct it cannot import, with its line and column."""
    from dirax.glsl.translate import ModuleWriter

    if isinstance(params, str):
        params = [p for p in params.split(",") if p]
    return ModuleWriter(source, name, params, size, filename).python()


def from_glsl(
    source: str, params=(), size=None, name: str | None = None, filename="<glsl>"
) -> Program:
    """A Shadertoy-style fragment shader (`mainImage(out vec4, in vec2)`) as a dirax program.

    `params` names consts / #defines to make parameters (besides uniforms and globals whose
    line ends in `// dirax: param LO HI`); `size` = (width, height) is iResolution (else the
    file's `// dirax: size W H`, else 256x256). The program returns fragColor.rgb."""
    if not isinstance(source, str):
        raise GlslImportError(f"from_glsl takes GLSL source text, got {type(source).__name__}")
    name = name or "shader"
    code = glsl_to_python(source, params, size, name, filename)
    return run_python(code, name, filename)


def run_python(code: str, name: str, filename: str) -> Program:
    """Execute generated source as a module; its one program."""
    where = f"{filename}.py"
    linecache.cache[where] = (len(code), None, code.splitlines(True), where)
    module = ModuleType(f"dirax_glsl_{name}")
    module.__file__ = where
    try:
        exec(compile(code, where, "exec"), module.__dict__)
        programs = [v for v in vars(module).values() if isinstance(v, Program)]
        assert len(programs) == 1, "the translator writes exactly one program"
        traced = programs[0].graph  # trace now: a shader that cannot be traced is refused here
        assert traced.outputs, "a program has outputs"
    except DiraxError as error:
        raise GlslImportError(
            f"{filename}: the imported program cannot be traced: {error}\n(`dirax import "
            f"{filename} -o -` prints the Python it was translated into)"
        ) from None
    return programs[0]


def load_glsl(path: str | os.PathLike, params=(), size=None) -> Program:
    """The program a .glsl file is (named after the file)."""
    file = Path(path)
    try:
        source = file.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise GlslImportError(f"cannot read {str(file)!r}: {error}") from None
    return from_glsl(source, params, size, name=file.stem, filename=str(file))
