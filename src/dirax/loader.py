"""Turning what a user names on the command line into a `Program`: a built-in or a .py file.

Sits on top of the pipeline, beside the CLI: it finds the program; tracing and running it are
the core's job. A spec is a built-in name (`circle`), a path (`shader.py`, when the file
defines exactly one program) or a path and a name (`shader.py:glow`). Every failure is a
`ProgramLoadError` that says what went wrong, where, and what to do instead.

`load_source` widens a spec to the SOURCE of `dirax export` and `dirax view`: also a fit
result folder (params.json, with the components the fit pruned under "$removed", and
summary.json naming the program); `read_params` reads a params JSON file. Both live here,
below the CLI, so that `dirax.view` can use them without importing `dirax.cli`.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import sys
import traceback
from pathlib import Path
from types import ModuleType

from dirax.errors import DiraxError, ParamError, ProgramLoadError
from dirax.program import Program
from dirax.shaders import BUILTINS

GLSL_SUFFIX = ".glsl"  # a SHADER ending so is imported from GLSL
REMOVED_KEY = "$removed"  # params.json: components pruned away (dirax render honours it)

_JSON_KINDS = {
    list: "an array",
    str: "a string",
    int: "a number",
    float: "a number",
    bool: "a boolean",
    type(None): "null",
}


def load_program(spec: str) -> Program:
    """The program a spec names: a built-in name, `path.py`, `path.py:name` or `path.glsl`
    (a Shadertoy-style shader, imported by `dirax.glsl`)."""
    if spec in BUILTINS:
        return BUILTINS[spec]
    if spec.lower().endswith(GLSL_SUFFIX):
        return _glsl_program(Path(spec))
    path, name = _split(spec)
    if path is None:
        raise ProgramLoadError(
            f"no built-in program {spec!r}; the built-ins are: {', '.join(BUILTINS)}. "
            "To load your own, give a path to a .py file (path.py or path.py:name)"
        )
    programs = _programs_in(path)
    return _pick(programs, path, name)


def _glsl_program(path: Path) -> Program:
    from dirax.glsl import load_glsl

    if not path.is_file():
        what = "is a folder, not a file" if path.is_dir() else "does not exist"
        raise ProgramLoadError(f"cannot load {str(path)!r}: the GLSL file {what}")
    return load_glsl(path)


def _split(spec: str) -> tuple[Path | None, str | None]:
    """(path, name) for a file spec, (None, None) for something that is not one."""
    head, sep, tail = spec.rpartition(":")
    if sep and tail.isidentifier() and head.endswith(".py"):
        return Path(head), tail
    if spec.endswith(".py") or os.sep in spec or "/" in spec:
        return Path(spec), None
    return None, None


def _programs_in(path: Path) -> dict[str, Program]:
    """Run the file as a module; its programs by attribute name (those defined in it first)."""
    if not path.is_file():
        what = "is a folder, not a file" if path.is_dir() else "does not exist"
        raise ProgramLoadError(
            f"cannot load {str(path)!r}: the file {what}. Give a built-in name "
            f"({', '.join(BUILTINS)}) or the path to a .py file defining a @dx.program"
        )
    try:
        source = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise ProgramLoadError(f"cannot read {str(path)!r}: {error}") from None
    try:
        code = compile(source, str(path), "exec")
    except SyntaxError as error:
        raise ProgramLoadError(_syntax_message(path, error)) from None
    module = _run(path, code)
    found = {k: v for k, v in vars(module).items() if isinstance(v, Program)}
    own = {k: v for k, v in found.items() if getattr(v.fn, "__module__", None) == module.__name__}
    return own or found


def _syntax_message(path: Path, error: SyntaxError) -> str:
    line = error.lineno or 0
    text = (error.text or "").rstrip("\n")
    shown = f"\n    {text.strip()}" if text.strip() else ""
    return (
        f"{path}:{line}: syntax error: {error.msg}{shown}\n"
        "Fix the file so that Python can import it, then run dirax again."
    )


def _run(path: Path, code) -> ModuleType:
    """Execute compiled code as a fresh module (its folder importable while it runs)."""
    digest = hashlib.sha1(str(path.resolve()).encode()).hexdigest()[:10]
    module_name = f"dirax_user_{path.stem if path.stem.isidentifier() else 'file'}_{digest}"
    spec = importlib.util.spec_from_loader(module_name, loader=None, origin=str(path))
    assert spec is not None, "without a loader to ask, spec_from_loader always builds a spec"
    module = importlib.util.module_from_spec(spec)
    module.__file__ = str(path)
    folder = str(path.resolve().parent)
    sys.modules[module_name] = module
    sys.path.insert(0, folder)
    try:
        exec(code, module.__dict__)
    except (Exception, SystemExit) as error:
        del sys.modules[module_name]
        raise ProgramLoadError(_import_message(path, error)) from None
    finally:
        if folder in sys.path:
            sys.path.remove(folder)
    return module


def _import_message(path: Path, error: BaseException) -> str:
    frames = traceback.extract_tb(error.__traceback__)
    own = [f for f in frames if os.path.abspath(f.filename) == os.path.abspath(path)]
    where = f"{path}:{own[-1].lineno}" if own else str(path)
    code = f"\n    {own[-1].line}" if own and own[-1].line else ""
    return (
        f"{where}: importing the file raised {type(error).__name__}: {error}{code}\n"
        "Fix the error so that the file imports cleanly, then run dirax again."
    )


def _pick(programs: dict[str, Program], path: Path, name: str | None) -> Program:
    if not programs:
        raise ProgramLoadError(
            f"{path} is not a program file: it defines no dirax program. Decorate a function "
            "with @dx.program(params={...}, axes=('x', 'y')) at the top level of the file"
        )
    if name is not None:
        if name in programs:
            return programs[name]
        by_name = [p for p in programs.values() if p.name == name]
        if by_name:
            return by_name[0]
        raise ProgramLoadError(
            f"{path} defines no program called {name!r}; it defines: {', '.join(programs)}"
        )
    distinct = {id(p): k for k, p in programs.items()}
    if len(distinct) > 1:
        names = ", ".join(distinct.values())
        first = next(iter(distinct.values()))
        raise ProgramLoadError(
            f"{path} defines {len(distinct)} programs ({names}); pick one with "
            f"{path}:NAME, e.g. {path}:{first}"
        )
    return next(iter(programs.values()))


# --- params files and export/view sources -------------------------------------------------------


def read_params(path: str) -> dict:
    """A params JSON file: an object mapping parameter names to numbers or lists of numbers."""
    file = Path(path)
    if not file.is_file():
        raise ParamError(f"--params: the file {path!r} does not exist")
    try:
        data = json.loads(file.read_text(encoding="utf-8"))
    except json.JSONDecodeError as error:
        raise ParamError(
            f"{path}:{error.lineno}:{error.colno}: not valid JSON ({error.msg}); write an object "
            'such as {"r": 40, "color": [1, 0.5, 0]}'
        ) from None
    except (OSError, UnicodeDecodeError) as error:
        raise ParamError(f"--params: cannot read {path!r}: {error}") from None
    if not isinstance(data, dict):
        raise ParamError(
            f"{path}: expected a JSON object mapping parameter names to values, got "
            f"{_JSON_KINDS.get(type(data), 'a value')}; write e.g. "
            + '{"r": 40, "color": [1, 0.5, 0]}'
        )
    return data


def _is_program_spec(source: str) -> bool:
    head, sep, tail = source.rpartition(":")
    return (
        source in BUILTINS
        or source.endswith(".py")
        or source.lower().endswith(GLSL_SUFFIX)
        or (bool(sep) and head.endswith(".py"))
    )


def _fit_program(folder: Path, spec: str | None) -> Program:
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
            f"({', '.join(BUILTINS)}); give its file with --program path/to/file.py (or .glsl)"
        )
    return load_program(name)


def load_source(source: str, program_spec: str | None = None, params_file: str | None = None):
    """(program, params dict, where the params came from or None) for an export SOURCE."""
    folder = Path(source)
    origin: str | None  # where the params came from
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
        params = read_params(str(params_path))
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
        params = read_params(str(Path(params_file))) if params_file else {}
        origin = params_file
    return _without_pruned(program, params, origin), params, origin


def _without_pruned(program: Program, params: dict, origin: str | None) -> Program:
    """`program` less the components a fit pruned (popped from `params`, under "$removed")."""
    removed = params.pop(REMOVED_KEY, None)
    if removed is None:
        return program
    if not isinstance(removed, list) or not all(isinstance(r, str) for r in removed):
        raise ParamError(
            f'{origin}: "{REMOVED_KEY}" lists the components a fit pruned, as strings; '
            f"got {removed!r}"
        )
    try:
        return program.without(removed) if removed else program
    except ParamError as error:
        raise ParamError(f"{origin}: {error}") from None
