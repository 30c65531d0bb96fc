"""The `dirax` command line: list, info and render programs. The only module that prints.

Sits on top of everything: it loads a program (`dirax.loader`), asks the core to analyse or
render it, and turns the result into text or a PNG. Every error dirax raises on purpose
(`DiraxError`), and failures to write the output, are printed as `dirax: error: ...` with exit
status 2; warnings (NaN/Inf, out-of-range parameters) as `dirax: warning: ...`.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import warnings
from pathlib import Path

import numpy as np

from dirax import NonFiniteWarning, ParamRangeWarning
from dirax.cli_compare import add_compare_parsers
from dirax.cli_export import add_export_parsers
from dirax.cli_fit import add_fit_parsers
from dirax.cli_sequence import add_sequence_parsers
from dirax.cli_smooth import add_smooth_parsers, render_program
from dirax.cli_view import add_view_parsers
from dirax.errors import DiraxError, ParamError
from dirax.loader import load_program
from dirax.optimize.report import REMOVED_KEY
from dirax.optimize.space import resampled
from dirax.shaders import BUILTINS, default_size

EXIT_ERROR = 2
_SIZE = re.compile(r"\s*(\d+)\s*[xX]\s*(\d+)\s*")
_JSON_KINDS = {
    list: "an array",
    str: "a string",
    int: "a number",
    float: "a number",
    bool: "a boolean",
    type(None): "null",
}


def _first_line(doc: str | None) -> str:
    """The docstring's first sentence (lines of its first paragraph joined, up to a full stop
    before a capital), cut at a word near 110 characters."""
    paragraph = " ".join((doc or "").strip().split("\n\n")[0].split())
    if not paragraph:
        return "(no description)"
    end = re.search(r"\.\s+(?=[A-Z])", paragraph)
    sentence = paragraph if end is None else paragraph[: end.start() + 1]
    if len(sentence) <= 110:
        return sentence
    return sentence[:110].rsplit(" ", 1)[0].rstrip(",;:") + " ..."


def _count(program) -> str:
    values = sum(p.size for p in program.params)
    declared = len(program.params)
    if values == declared:
        return f"{declared} params"
    return f"{declared} params ({values} values)"


# --- commands ----------------------------------------------------------------------------------


def cmd_list(args, out) -> int:
    width = max(len(name) for name in BUILTINS)
    for name, program in BUILTINS.items():
        print(f"{name:<{width}}  {_count(program):<22}  {_first_line(program.__doc__)}", file=out)
    return 0


def _fmt_value(value, collapse: bool = False) -> str:
    if isinstance(value, tuple) and collapse and len(set(value)) == 1:
        return _fmt_value(value[0])
    if isinstance(value, tuple):
        return "(" + ", ".join(_fmt_value(v) for v in value) + ")"
    return f"{value:g}"


def cmd_info(args, out) -> int:
    program = load_program(args.shader)
    info = program.info()
    print(f"program   {info['name']}", file=out)
    print(f"about     {_first_line(program.__doc__)}", file=out)
    print(f"axes      {', '.join(info['axes'])}", file=out)
    channels = info["channels"]
    print(f"output    {'scalar' if channels == 0 else f'vec{channels}'}", file=out)
    if len(info["axes"]) == 2:
        w, h = default_size(program)
        print(f"size      {w}x{h} (default for render)", file=out)
    print(f"nodes     {info['nodes']}", file=out)
    ops = ", ".join(f"{op} {n}" for op, n in sorted(info["ops"].items(), key=lambda kv: -kv[1]))
    print(f"ops       {ops}", file=out)
    print(f"params    {_count(program)}", file=out)
    for p in info["params"]:
        shape = "scalar" if not p["shape"] else f"vec{p['shape'][0]}"
        lo, hi = p["range"]
        size = p["shape"][0] if p["shape"] else 1
        if p["dirac"] and len(p["dirac"]) == size:
            dirac = "Dirac"
        elif p["dirac"]:
            dirac = f"Dirac in components {p['dirac']}"
        else:
            dirac = "-"
        print(
            f"  {p['name']:<16} {shape:<7} default {_fmt_value(p['default']):<22} "
            f"range [{_fmt_value(lo, True)}, {_fmt_value(hi, True)}]  {dirac}",
            file=out,
        )
    dirac_params = info["dirac_params"]
    print("Dirac params (move a discontinuity): " + (", ".join(dirac_params) or "none"), file=out)
    cont = info["output_continuous"]
    if all(cont):
        text = "continuous"
    elif not any(cont):
        text = "discontinuous"
    else:
        text = ", ".join(
            f"channel{i} {'continuous' if c else 'discontinuous'}" for i, c in enumerate(cont)
        )
    print(f"output continuity: {text}", file=out)
    if args.dump:
        from dirax.compile import compile_graph
        from dirax.ir import dump

        print(dump(compile_graph(program)), file=out)
    return 0


def parse_size(text: str) -> tuple[int, int]:
    """'256x256' -> (256, 256); anything else is a DiraxError that shows the expected form."""
    match = _SIZE.fullmatch(text)
    if not match:
        raise DiraxError(f"--size: expected WxH such as 256x256, got {text!r}")
    w, h = int(match.group(1)), int(match.group(2))
    if w < 1 or h < 1:
        raise DiraxError(f"--size: width and height must be at least 1, got {text!r}")
    return w, h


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


def to_image(array: np.ndarray):
    """A rendered array -> Pillow image: scalar grey, vec2 RG(B=0), vec3 RGB, vec4 RGBA."""
    from PIL import Image

    array = np.nan_to_num(np.asarray(array, dtype=np.float64), nan=0.0, posinf=1.0, neginf=0.0)
    pixels = np.round(np.clip(array, 0.0, 1.0) * 255.0).astype(np.uint8)
    if pixels.ndim == 2:
        return Image.fromarray(pixels, mode="L")
    channels = pixels.shape[-1]
    if channels == 2:
        pixels = np.concatenate([pixels, np.zeros_like(pixels[..., :1])], axis=-1)
        channels = 3
    if channels == 1:
        return Image.fromarray(pixels[..., 0], mode="L")
    return Image.fromarray(pixels, mode="RGB" if channels == 3 else "RGBA")


def _output_path(text: str | None, program) -> Path:
    path = Path(text) if text else Path(f"{program.name}.png")
    if path.suffix.lower() != ".png":
        raise DiraxError(
            f"-o: dirax render writes PNG images; give a path ending in .png, got {text!r}"
        )
    folder = path.parent
    if not folder.is_dir():
        raise DiraxError(
            f"cannot write {str(path)!r}: the folder {str(folder)!r} does not exist; "
            f"create it first (mkdir -p {folder}) or pick another -o path"
        )
    return path


def cmd_render(args, out) -> int:
    base, program = render_program(args.shader, args.smooth)
    if len(program.axes) != 2:
        raise DiraxError(
            f"dirax render draws images over two axes; program {program.name!r} has axes "
            f"{program.axes}"
        )
    if not 0 <= args.seed < 2**32:
        raise DiraxError(f"--seed: expected an integer in [0, 2**32), got {args.seed}")
    width, height = parse_size(args.size) if args.size else default_size(base)
    params = read_params(args.params) if args.params else {}
    removed = params.pop(REMOVED_KEY, None)  # components a fit pruned (params.json)
    if removed and args.smooth:
        raise DiraxError(
            "--smooth renders the program a variant was tuned for; drop the "
            f"pruned components ({REMOVED_KEY}) from --params"
        )
    if removed:
        program = program.without(removed)
    if args.scale is not None and args.smooth:
        raise DiraxError(
            "--smooth draws a variant over the layout it was tuned for, so it cannot be "
            "rescaled (--scale); --size crops that layout. Tune at another size with "
            "dirax smooth --size WxH to render smaller"
        )
    if args.scale is not None:
        if args.size:
            raise DiraxError("give --size (pixels of the layout) or --scale, not both")
        if not 0 < args.scale <= 16:
            raise DiraxError(f"--scale must be in (0, 16], got {args.scale}")
        w0, h0 = default_size(program)
        width, height = max(1, round(w0 * args.scale)), max(1, round(h0 * args.scale))
        program = resampled(program, (width, height))
    path = _output_path(args.output, program)  # checked before the (possibly slow) render
    try:
        image = program.render(
            width, height, params, backend=args.backend, seed=args.seed, check=args.check
        )
    except ParamError as error:
        if args.params:
            raise ParamError(f"{args.params}: {error}") from None
        raise
    picture = to_image(image)
    try:
        picture.save(path, format="PNG")
    except OSError as error:
        raise DiraxError(f"cannot write {str(path)!r}: {error}") from None
    print(f"wrote {path} ({width}x{height}, {picture.mode})", file=out)
    return 0


def signed_to_image(values: np.ndarray):
    """A signed map -> RGB: red where positive, blue where negative, black at zero; full
    intensity at the 99th percentile of the nonzero magnitudes (returned as the scale)."""
    from PIL import Image

    values = np.nan_to_num(np.asarray(values, dtype=np.float64))
    magnitude = np.abs(values)
    nonzero = magnitude[magnitude > 0]
    scale = float(np.percentile(nonzero, 99)) if nonzero.size else 1.0
    level = np.clip(magnitude / scale, 0.0, 1.0)
    rgb = np.zeros((*values.shape, 3))
    rgb[..., 0] = np.where(values > 0, level, 0.0)
    rgb[..., 2] = np.where(values < 0, level, 0.0)
    return Image.fromarray(np.round(rgb * 255).astype(np.uint8), mode="RGB"), scale


def cmd_grad_map(args, out) -> int:
    program = load_program(args.shader)
    if len(program.axes) != 2:
        raise DiraxError(
            f"grad-map draws images over two axes; {program.name!r} has {program.axes}"
        )
    width, height = parse_size(args.size) if args.size else default_size(program)
    params = read_params(args.params) if args.params else {}
    path = _output_path(args.output or f"{program.name}_d{args.param}.png", program)
    gmap = program.gradient_map(
        params,
        args.param,
        width,
        height,
        method=args.method,
        backend=args.backend,
        step=args.step,
    )
    spec = next(p for p in program.params if p.name == args.param)
    if spec.is_vector:
        if not 0 <= args.component < spec.size:
            raise DiraxError(
                f"--component: {args.param!r} has components 0..{spec.size - 1}, "
                f"got {args.component}"
            )
        gmap = gmap[..., args.component]
    if program.output_size:
        gmap = gmap.sum(axis=-1)  # d (sum of channels) / d param, per pixel
    picture, scale = signed_to_image(gmap)
    try:
        picture.save(path, format="PNG")
    except OSError as error:
        raise DiraxError(f"cannot write {str(path)!r}: {error}") from None
    print(
        f"wrote {path} (d pixel / d {args.param} by {args.method}, {width}x{height}; "
        f"sum over pixels {gmap.sum():.6g}; red +, blue -, full colour at |v| = {scale:.3g})",
        file=out,
    )
    return 0


# --- argument parsing --------------------------------------------------------------------------

SPEC_HELP = "a built-in name (see `dirax list`), path/to/file.py, or path/to/file.py:NAME"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dirax",
        description="dirax: render, inspect and list discontinuous programs such as shaders.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    p_list = sub.add_parser(
        "list",
        help="list the built-in programs",
        description="List the built-in programs with a one-line description and parameter counts.",
    )
    p_list.set_defaults(run=cmd_list)

    p_info = sub.add_parser(
        "info",
        help="describe a program: parameters, Dirac parameters, ops",
        description="Describe a program: axes, node count, op histogram, parameters (shape, "
        "default, range), which parameters are Dirac (move a discontinuity), output continuity.",
    )
    p_info.add_argument("shader", metavar="SHADER", help=SPEC_HELP)
    p_info.add_argument("--dump", action="store_true", help="also print the program's IR")
    p_info.set_defaults(run=cmd_info)

    p_render = sub.add_parser(
        "render",
        help="render a program to a PNG image",
        description="Render a program over a pixel grid and write a PNG (floats clipped to "
        "[0, 1]; scalar -> grey, vec2 -> RG, vec3 -> RGB, vec4 -> RGBA).",
    )
    p_render.add_argument("shader", metavar="SHADER", help=SPEC_HELP)
    p_render.add_argument(
        "--params",
        metavar="FILE.json",
        help='JSON object of parameter values, e.g. {"r": 40, "color": [1, 0.5, 0]}',
    )
    p_render.add_argument(
        "--size",
        metavar="WxH",
        help="image size in pixels, e.g. 256x256 (default: the program's own, else 256x256)",
    )
    p_render.add_argument(
        "--scale",
        type=float,
        help="the program's whole layout at this many output pixels per layout pixel, e.g. "
        "0.25 renders a 960x640 layout at 240x160 (instead of --size, which crops)",
    )
    p_render.add_argument(
        "-o", "--output", metavar="OUT.png", help="output file (default: NAME.png here)"
    )
    p_render.add_argument(
        "--backend", choices=("jax", "numpy"), default="jax", help="backend (default: jax)"
    )
    p_render.add_argument(
        "--check",
        action="store_true",
        help="fail on NaN/Inf and name the first node that produced one",
    )
    p_render.add_argument("--seed", type=int, default=0, help="seed of dx.random (default: 0)")
    p_render.add_argument(
        "--smooth",
        metavar="VARIANT.json",
        help="render the program smoothed by a variant file of `dirax smooth` (antialiased)",
    )
    p_render.set_defaults(run=cmd_render)

    p_grad = sub.add_parser(
        "grad-map",
        help="write a red/blue image of d pixel / d parameter",
        description="Per pixel, the derivative of the pixel (summed over channels) with respect "
        "to one parameter, as a signed image: red positive, blue negative, black zero. With "
        "--method adelta the jumps are seen (edges light up); with ad they are not.",
    )
    p_grad.add_argument("shader", metavar="SHADER", help=SPEC_HELP)
    p_grad.add_argument("--param", required=True, help="the parameter to differentiate by")
    p_grad.add_argument(
        "--component", type=int, default=0, help="component of a vector parameter (default 0)"
    )
    p_grad.add_argument(
        "--method", choices=("adelta", "ad", "fd"), default="adelta", help="default: adelta"
    )
    p_grad.add_argument("--step", type=float, default=1e-3, help="FD step (default 1e-3)")
    p_grad.add_argument("--params", metavar="FILE.json", help="JSON object of parameter values")
    p_grad.add_argument("--size", metavar="WxH", help="image size (default: the program's own)")
    p_grad.add_argument(
        "-o", "--output", metavar="OUT.png", help="output file (default: NAME_dPARAM.png)"
    )
    p_grad.add_argument(
        "--backend", choices=("jax", "numpy"), default="jax", help="backend (default: jax)"
    )
    p_grad.set_defaults(run=cmd_grad_map)
    add_fit_parsers(sub)
    add_compare_parsers(sub)
    add_export_parsers(sub)
    add_view_parsers(sub)
    add_sequence_parsers(sub)
    add_smooth_parsers(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the dirax command line; returns the exit status (0 ok, 2 error)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as done:  # --help, or a usage error argparse already printed
        return done.code if isinstance(done.code, int) else (0 if done.code is None else EXIT_ERROR)

    def show(message, category, filename, lineno, file=None, line=None):
        ours = issubclass(category, NonFiniteWarning | ParamRangeWarning)
        kind = "" if ours else f"{category.__name__}: "
        print(f"dirax: warning: {kind}{message}", file=sys.stderr)

    with warnings.catch_warnings():
        for category in (NonFiniteWarning, ParamRangeWarning):  # every one, not once per line
            warnings.filterwarnings("always", category=category)
        warnings.showwarning = show
        try:
            return args.run(args, sys.stdout)
        except DiraxError as error:
            print(f"dirax: error: {error}", file=sys.stderr)
        except OSError as error:
            print(f"dirax: error: {error}", file=sys.stderr)
    return EXIT_ERROR


if __name__ == "__main__":
    sys.exit(main())
