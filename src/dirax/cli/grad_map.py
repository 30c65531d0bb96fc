"""The `dirax grad-map` command: d pixel / d parameter as a red/blue PNG.

Part of the command line (`dirax.cli.main` registers `add_parser`); the derivatives come from
`Program.gradient_map` (Aδ, AD or finite differences), this module colours and writes them.
"""

from __future__ import annotations

import numpy as np

from dirax.cli.args import (
    SPEC_HELP,
    add_backend_argument,
    add_max_memory_argument,
    parse_size,
    read_params,
)
from dirax.cli.output import png_output_path, save_png
from dirax.compile import CompileOptions, check_memory, memory_estimate
from dirax.errors import DiraxError
from dirax.gradients import ASSIGNMENTS, MAP_ASSIGNMENT
from dirax.loader import load_program
from dirax.shaders import default_size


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


def _one_component(gmap: np.ndarray, program, args) -> np.ndarray:
    """The map of --component of a vector parameter; a scalar parameter's map as it is."""
    spec = next(p for p in program.params if p.name == args.param)
    if not spec.is_vector:
        return gmap
    if not 0 <= args.component < spec.size:
        raise DiraxError(
            f"--component: {args.param!r} has components 0..{spec.size - 1}, got {args.component}"
        )
    return gmap[..., args.component]


# float64 temporaries per pixel of signed_to_image (values, magnitude, level, rgb, ...)
MAP_IMAGE_BYTES = 64


def check_map_memory(program, name: str, width: int, height: int, args) -> None:
    """Refuse a map that cannot fit (MemoryLimitError): one evaluation of the gradient graph
    (its tile working set, one cotangent per channel, the parameter's density fields), the
    float64 map and the colouring's temporaries; for fd two renders per component."""
    spec = next((p for p in program.params if p.name == name), None)
    if spec is None:
        return  # gradient_map names the parameters there are
    samples, channels = width * height, max(program.output_size, 1)
    transform = None if args.method == "fd" else args.method
    options = CompileOptions(transform=transform, backend=args.backend, shape=(width, height))
    estimate = memory_estimate(program, options)
    estimate = estimate.plus("cotangents and density fields", samples * (channels + spec.size) * 4)
    estimate = estimate.plus("the map", samples * channels * spec.size * 8)
    estimate = estimate.plus("the PNG", samples * MAP_IMAGE_BYTES)
    check_memory(
        estimate,
        args.max_memory,
        f"dirax grad-map of {program.name} at {width}x{height} ({args.method})",
        "Use a smaller --size.",
    )


def cmd_grad_map(args, out) -> int:
    program = load_program(args.shader)
    if len(program.axes) != 2:
        raise DiraxError(
            f"grad-map draws images over two axes; {program.name!r} has {program.axes}"
        )
    width, height = parse_size(args.size) if args.size else default_size(program)
    params = read_params(args.params) if args.params else {}
    path = png_output_path(args.output or f"{program.name}_d{args.param}.png", program)
    check_map_memory(program, args.param, width, height, args)
    gmap = program.gradient_map(
        params,
        args.param,
        width,
        height,
        method=args.method,
        backend=args.backend,
        step=args.step,
        assignment=args.assignment,
    )
    gmap = _one_component(gmap, program, args)
    if program.output_size:
        gmap = gmap.sum(axis=-1)  # d (sum of channels) / d param, per pixel
    picture, scale = signed_to_image(gmap)
    save_png(picture, path)
    print(
        f"wrote {path} (d pixel / d {args.param} by {args.method}, {width}x{height}; "
        f"sum over pixels {gmap.sum():.6g}; red +, blue -, full colour at |v| = {scale:.3g})",
        file=out,
    )
    return 0


def add_parser(sub) -> None:
    """Register `dirax grad-map` on an argparse subparsers object."""
    p = sub.add_parser(
        "grad-map",
        help="write a red/blue image of d pixel / d parameter",
        description="Per pixel, the derivative of the pixel (summed over channels) with respect "
        "to one parameter, as a signed image: red positive, blue negative, black zero. With "
        "--method adelta the jumps are seen (edges light up); with ad they are not.",
    )
    p.add_argument("shader", metavar="SHADER", help=SPEC_HELP)
    p.add_argument("--param", required=True, help="the parameter to differentiate by")
    p.add_argument(
        "--component", type=int, default=0, help="component of a vector parameter (default 0)"
    )
    p.add_argument(
        "--method", choices=("adelta", "ad", "fd"), default="adelta", help="default: adelta"
    )
    p.add_argument(
        "--assignment",
        choices=ASSIGNMENTS,
        default=MAP_ASSIGNMENT,
        help=f"adelta: which pixel keeps an edge's jump: root (the pixels the edge crosses) "
        f"or average (half to each sample beside it, the dissertation's) (default: "
        f"{MAP_ASSIGNMENT})",
    )
    p.add_argument("--step", type=float, default=1e-3, help="FD step (default 1e-3)")
    p.add_argument("--params", metavar="FILE.json", help="JSON object of parameter values")
    p.add_argument("--size", metavar="WxH", help="image size (default: the program's own)")
    p.add_argument(
        "-o", "--output", metavar="OUT.png", help="output file (default: NAME_dPARAM.png)"
    )
    add_backend_argument(p)
    add_max_memory_argument(p)
    p.set_defaults(run=cmd_grad_map)


__all__ = ["add_parser", "check_map_memory", "cmd_grad_map", "signed_to_image"]
