"""The `dirax render` command: a program over a pixel grid, written as a PNG.

Part of the command line (`dirax.cli.main` registers `add_parser`); the pixels come from
`Program.render`. `--smooth VARIANT.json` renders the program smoothed by a variant file of
`dirax smooth` (`render_program`, with `dirax.tune.variants` and `dirax.smoothing`).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from dirax.cli.args import (
    SPEC_HELP,
    add_backend_argument,
    add_max_memory_argument,
    check_seed,
    is_scene,
    parse_size,
    read_params,
    scenes_module,
)
from dirax.cli.output import png_output_path, save_png
from dirax.compile import CompileOptions, check_memory
from dirax.errors import DiraxError, ParamError
from dirax.loader import REMOVED_KEY, load_program
from dirax.optimize.space import resampled
from dirax.program import render_estimate
from dirax.shaders import default_size

# rows converted to 8 bits at a time: the float64 temporaries of a band stay small however
# large the image (a whole 20000x20000 RGB image in float64 would be 9.6 GB per temporary)
BAND_VALUES = 2**20
BAND_TEMPORARIES = 4  # float64 arrays of one band alive at once (the band, nan_to_num, clip, x255)


def to_bytes(array: np.ndarray) -> np.ndarray:
    """Floats -> uint8 (NaN 0, +Inf 255, clipped to [0, 1] then scaled), band of rows by band."""
    array = np.asarray(array)
    pixels = np.empty(array.shape, dtype=np.uint8)
    row_values = max(1, int(np.prod(array.shape[1:])))
    step = max(1, BAND_VALUES // row_values)
    for start in range(0, array.shape[0], step):
        band = np.asarray(array[start : start + step], dtype=np.float64)
        band = np.nan_to_num(band, nan=0.0, posinf=1.0, neginf=0.0)
        pixels[start : start + step] = np.round(np.clip(band, 0.0, 1.0) * 255.0)
    return pixels


def image_bytes(samples: int, channels: int) -> int:
    """What `to_image` adds for an image of `samples` pixels: the float64 temporaries of one
    band, the uint8 array and Pillow's copy (4 bytes a pixel for RGB and RGBA, 1 for grey)."""
    kept = max(channels, 1) + (2 if channels == 2 else 0)  # vec2 gains a zero blue channel
    band = min(samples * max(channels, 1), BAND_VALUES) * 8 * BAND_TEMPORARIES
    return band + samples * (kept + (1 if channels <= 1 else 4))


def to_image(array: np.ndarray):
    """A rendered array -> Pillow image: scalar grey, vec2 RG(B=0), vec3 RGB, vec4 RGBA."""
    from PIL import Image

    pixels = to_bytes(array)
    if pixels.ndim == 2:
        return Image.fromarray(pixels, mode="L")
    channels = pixels.shape[-1]
    if channels == 2:
        pixels = np.concatenate([pixels, np.zeros_like(pixels[..., :1])], axis=-1)
        channels = 3
    if channels == 1:
        return Image.fromarray(pixels[..., 0], mode="L")
    return Image.fromarray(pixels, mode="RGB" if channels == 3 else "RGBA")


def _scene_program(spec: str, data: dict | None, smooth: str | None):
    """The scene `spec` of dirax.scenes, built as the variant file (if any) was tuned."""
    scene = (data or {}).get("scene") or {}
    if scene and scene.get("name") != spec:
        raise DiraxError(f"{smooth} was tuned for the scene {scene.get('name')!r}, not {spec!r}")
    size = (data or {}).get("size")
    return scenes_module().scene(
        spec,
        geometry=scene.get("geometry", "plane"),
        parallax=scene.get("parallax", "none"),
        size=tuple(size) if isinstance(size, list) and len(size) == 2 else None,
    )


def render_program(spec: str, smooth: str | None):
    """The program `dirax render` draws: `spec` loaded (a scene name too), or its smoothed
    variant from a variant file. Every problem with the file is a DiraxError raised before
    anything is rendered or written."""
    data = None
    if smooth is not None:
        from dirax.tune.variants import read_variant_file

        data = read_variant_file(smooth)
    program = _scene_program(spec, data, smooth) if is_scene(spec) else load_program(spec)
    if data is None or smooth is None:  # both or neither: data is the file `smooth` names
        return program, program
    from dirax.smoothing import smooth as smooth_program
    from dirax.tune.variants import Space, variant_from_json

    space = Space.of(program)
    variant = variant_from_json(space, data, smooth)
    sigma = data.get("sigma", 0.5)
    if isinstance(sigma, bool) or not isinstance(sigma, int | float) or not sigma > 0:
        raise DiraxError(f'{smooth}: "sigma" must be a positive number, got {sigma!r}')
    return program, smooth_program(program, float(sigma), "none", space.node_rules(variant))


def _scaled(program, args):
    """(program, width, height) for --scale: the whole layout resampled to fewer pixels."""
    if args.smooth:
        raise DiraxError(
            "--smooth draws a variant over the layout it was tuned for, so it cannot be "
            "rescaled (--scale); --size crops that layout. Tune at another size with "
            "dirax smooth --size WxH to render smaller"
        )
    if args.size:
        raise DiraxError("give --size (pixels of the layout) or --scale, not both")
    if not 0 < args.scale <= 16:
        raise DiraxError(f"--scale must be in (0, 16], got {args.scale}")
    w0, h0 = default_size(program)
    width, height = max(1, round(w0 * args.scale)), max(1, round(h0 * args.scale))
    return resampled(program, (width, height)), width, height


def check_render_memory(program, width: int, height: int, backend: str, max_memory) -> None:
    """Refuse (MemoryLimitError) a render whose evaluation and PNG conversion together would
    not fit in `max_memory` (None: the memory available), before anything is allocated."""
    smoothing = getattr(program, "options", None)
    if smoothing is not None and hasattr(program, "program"):  # a smoothed program
        # the transform with an empty constant-rho table (every rho 0): the graph has the same
        # nodes, and measuring the real table is an evaluation, which the estimate must precede
        if smoothing.rho_table is None:
            smoothing = replace(smoothing, rho_table={})
        options = CompileOptions(transform="smooth", smoothing=smoothing)
        program = program.program
    else:
        options = CompileOptions()
    options = CompileOptions(
        transform=options.transform,
        smoothing=options.smoothing,
        backend=backend,
        shape=(width, height),
    )
    estimate = render_estimate(program, options).plus(
        "the PNG", image_bytes(width * height, program.output_size)
    )
    check_memory(
        estimate,
        max_memory,
        f"dirax render {program.name} at {width}x{height} ({backend})",
        "Render a smaller --size (or --scale).",
    )


def cmd_render(args, out) -> int:
    base, program = render_program(args.shader, args.smooth)
    if len(program.axes) != 2:
        raise DiraxError(
            f"dirax render draws images over two axes; program {program.name!r} has axes "
            f"{program.axes}"
        )
    check_seed(args.seed)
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
    if args.scale is not None:
        program, width, height = _scaled(program, args)
    path = png_output_path(args.output, program)  # checked before the (possibly slow) render
    check_render_memory(program, width, height, args.backend, args.max_memory)
    try:
        image = program.render(
            width,
            height,
            params,
            backend=args.backend,
            seed=args.seed,
            check=args.check,
            max_memory=args.max_memory,
        )
    except ParamError as error:
        if args.params:
            raise ParamError(f"{args.params}: {error}") from None
        raise
    picture = to_image(image)
    save_png(picture, path)
    print(f"wrote {path} ({width}x{height}, {picture.mode})", file=out)
    return 0


def add_parser(sub) -> None:
    """Register `dirax render` on an argparse subparsers object."""
    p = sub.add_parser(
        "render",
        help="render a program to a PNG image",
        description="Render a program over a pixel grid and write a PNG (floats clipped to "
        "[0, 1]; scalar -> grey, vec2 -> RG, vec3 -> RGB, vec4 -> RGBA).",
    )
    p.add_argument("shader", metavar="SHADER", help=SPEC_HELP)
    p.add_argument(
        "--params",
        metavar="FILE.json",
        help='JSON object of parameter values, e.g. {"r": 40, "color": [1, 0.5, 0]}',
    )
    p.add_argument(
        "--size",
        metavar="WxH",
        help="image size in pixels, e.g. 256x256 (default: the program's own, else 256x256)",
    )
    p.add_argument(
        "--scale",
        type=float,
        help="the program's whole layout at this many output pixels per layout pixel, e.g. "
        "0.25 renders a 960x640 layout at 240x160 (instead of --size, which crops)",
    )
    p.add_argument("-o", "--output", metavar="OUT.png", help="output file (default: NAME.png here)")
    add_backend_argument(p)
    p.add_argument(
        "--check",
        action="store_true",
        help="fail on NaN/Inf and name the first node that produced one",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of dx.random (default: 0)")
    add_max_memory_argument(p)
    p.add_argument(
        "--smooth",
        metavar="VARIANT.json",
        help="render the program smoothed by a variant file of `dirax smooth` (antialiased)",
    )
    p.set_defaults(run=cmd_render)


__all__ = [
    "add_parser",
    "check_render_memory",
    "cmd_render",
    "image_bytes",
    "render_program",
    "to_bytes",
    "to_image",
]
