"""What the command modules share on the input side: exit codes, argument values, help texts.

Part of the command line (`dirax.cli`): every command module imports this one (and
`dirax.cli.output`), never `dirax.cli.main` nor another command module, so the CLI has no
import circle. Here lives the one `parse_size`, the one `read_params` (defined in
`dirax.loader`, which `dirax.view` uses too, and exported from here), the one exit-code
table, the `add_argument` calls that several commands repeat word for word, and the SYNTH
argument of the synth commands (`make_synth`, `read_options`).
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

from dirax.errors import DiraxError
from dirax.loader import read_params

# exit statuses of `dirax`: 0 done, 2 a DiraxError or a failed write (or an argparse usage
# error), 130 a fit or comparison stopped by Ctrl-C (its checkpoint kept), as a shell reports
# a SIGINT
EXIT_OK = 0
EXIT_ERROR = 2
EXIT_INTERRUPTED = 130

SPEC_HELP = (
    "a built-in name (see `dirax list`), path/to/file.py, path/to/file.py:NAME, or a "
    "Shadertoy-style path/to/shader.glsl"
)
SHADER_HELP = "a built-in name, path/to/file.py[:NAME] or path/to/shader.glsl"
SOURCE_HELP = (
    "a fit result folder (dirax fit --out), a built-in name, path/to/file.py[:NAME] or "
    "path/to/shader.glsl"
)
BACKENDS = ("jax", "numpy")

_SIZE = re.compile(r"\s*([-+]?\d+)\s*[xX]\s*([-+]?\d+)\s*")
# options whose value may start with "-" (a negative size): argparse would take "-5x10" for an
# option and answer "expected one argument", so such a value is attached as --size=-5x10
DASH_VALUE_OPTIONS = ("--size",)
_DASH_VALUE = re.compile(r"-[\d.]")


def attach_dash_values(argv: list[str]) -> list[str]:
    """argv with `--size -5x10` rewritten as `--size=-5x10`, so a negative size reaches
    `parse_size` (and its message) instead of argparse's "expected one argument"."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        arg = argv[i]
        if arg == "--":  # everything after it is positional: leave it alone
            out.extend(argv[i:])
            break
        following = argv[i + 1] if i + 1 < len(argv) else None
        if arg in DASH_VALUE_OPTIONS and following and _DASH_VALUE.match(following):
            out.append(f"{arg}={following}")
            i += 2
            continue
        out.append(arg)
        i += 1
    return out


def parse_size(text: str) -> tuple[int, int]:
    """'256x256' -> (256, 256); anything else is a DiraxError that shows the expected form."""
    match = _SIZE.fullmatch(text)
    if not match:
        raise DiraxError(f"--size: expected WxH such as 256x256, got {text!r}")
    w, h = int(match.group(1)), int(match.group(2))
    if w < 1 or h < 1:
        raise DiraxError(f"--size: width and height must be at least 1, got {text!r}")
    return w, h


def optional_size(text: str | None) -> tuple[int, int] | None:
    """--size when given (parsed), else None: the command picks its own default."""
    return parse_size(text) if text else None


def check_seed(seed: int) -> None:
    """dx.random seeds are 32-bit: refuse the others before anything runs."""
    if not 0 <= seed < 2**32:
        raise DiraxError(f"--seed: expected an integer in [0, 2**32), got {seed}")


def scenes_module():
    """`dirax.scenes`, or None where it cannot be imported."""
    try:
        from dirax import scenes
    except ImportError:
        return None
    return scenes


def is_scene(name: str) -> bool:
    """Whether NAME is a scene of `dirax.scenes` (built with geometry and parallax options)."""
    scenes = scenes_module()
    return scenes is not None and name in scenes.SHADER_NAMES


def add_backend_argument(p) -> None:
    p.add_argument("--backend", choices=BACKENDS, default="jax", help="backend (default: jax)")


def add_max_memory_argument(p) -> None:
    """--max-memory of the commands that refuse what would not fit (`backends.memory`)."""
    p.add_argument(
        "--max-memory",
        metavar="SIZE",
        type=checked_memory,
        help="refuse a request whose memory estimate exceeds SIZE, e.g. 30G or 512M "
        "(default: the memory this machine has available now); raise it to run anyway",
    )


def checked_memory(text: str) -> str:
    """--max-memory as given, once it parses (argparse reports a bad one as a usage error)."""
    from dirax.backends.memory import parse_memory

    try:
        parse_memory(text)
    except DiraxError as error:
        raise argparse.ArgumentTypeError(str(error).replace("max memory: ", "")) from None
    return text


def add_program_argument(p) -> None:
    """--program of `dirax export` and `dirax view`: the program of a fit result folder."""
    p.add_argument(
        "--program",
        metavar="SHADER",
        help="the program of a fit result folder, when summary.json does not name a built-in",
    )


def add_target_arguments(p, default_out: str, iters_help: str) -> None:
    """The arguments `dirax fit` and `dirax compare` share: shader, target, out, size,
    iterations, restarts and seed."""
    p.add_argument("shader", metavar="SHADER", help=SHADER_HELP)
    p.add_argument("--target", required=True, help="the image to match (PNG or JPEG)")
    p.add_argument("--out", help=f"output directory (default: {default_out})")
    p.add_argument(
        "--size", metavar="WxH", help="render size (default: the target's, at most 480 wide)"
    )
    p.add_argument("--iters", type=int, default=2000, help=f"{iters_help} (default 2000)")
    p.add_argument(
        "--restarts",
        type=int,
        default=16,
        help="random initialisations, run as one batch (default 16)",
    )
    p.add_argument(
        "--seed", type=int, default=0, help="seed of initialisations and noise (default 0)"
    )


# --- the synth commands (synth-fit, synth-render, synth-compare) ---------------------------

SYNTH_HELP = "fm (the FM synth of Figure 4.1) or path/to/file.py[:NAME] (a program over t)"


def read_options(path: str | None) -> dict:
    """The JSON object of synth options in FILE ({} without one); errors name the file."""
    if path is None:
        return {}
    try:
        document = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as error:
        raise DiraxError(f"--options {path}: cannot read it ({error})") from None
    except json.JSONDecodeError as error:
        raise DiraxError(
            f"--options {path}: not JSON ({error}); write an object such as "
            '{"noise": true, "exp_release": false}'
        ) from None
    if not isinstance(document, dict):
        raise DiraxError(
            f"--options {path}: expected a JSON object of synth options, got "
            f"{type(document).__name__}"
        )
    return document


def make_synth(name: str, options: dict, rate: int, seconds: float):
    """The synth SYNTH names, laid out at `rate` for a clip of `seconds`."""
    if name == "fm":
        from dirax.audio import fm_synth, synth_options

        return fm_synth(synth_options(options), rate=rate, duration=max(seconds, 1e-3))
    if options:
        raise DiraxError("--options sets the FM synth's modules; a program file takes none")
    from dirax.loader import load_program

    return load_program(name)


def synth_for_target(args, options: dict, command: str, out):
    """(synth, target) of a synth command: the --target WAV read (what was done to it, mixed
    down or resampled, printed to `out`) and the synth laid out at its rate and length."""
    from dirax.audio.wav import load_target

    target = load_target(args.target, args.rate)
    for note in target.notes:
        print(f"dirax {command}: {note}", file=out)
    return make_synth(args.synth, options, target.rate, target.seconds), target


__all__ = [
    "BACKENDS",
    "EXIT_ERROR",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "SHADER_HELP",
    "SOURCE_HELP",
    "SPEC_HELP",
    "SYNTH_HELP",
    "add_backend_argument",
    "add_max_memory_argument",
    "add_program_argument",
    "add_target_arguments",
    "attach_dash_values",
    "make_synth",
    "read_options",
    "check_seed",
    "is_scene",
    "optional_size",
    "parse_size",
    "read_params",
    "scenes_module",
    "synth_for_target",
]
