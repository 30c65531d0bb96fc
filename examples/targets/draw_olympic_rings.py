"""Draw the Olympic-rings target image with Pillow alone (an independent renderer, no dirax).

A fitting target for the `olympic_rings` shader: the five-ring logo (blue, black, red on the
top row; yellow and green below) on white, 960x640, antialiased (drawn at 4x, downsampled with
LANCZOS). Each link alternates over/under as in the shader's defaults: a bottom ring passes
over the top ring at their left crossing and under it at the right one. The rings are drawn
top row first, then bottom row (so bottom rings cover every crossing), then each top ring's
arc around its right crossings is drawn again through a pie-slice mask. The layout is close to
the shader's defaults but not identical: thinner rings (inner/outer 0.78 instead of 0.8) and
centres moved by a few pixels.

    python examples/targets/draw_olympic_rings.py [--out PATH]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from PIL import Image, ImageChops, ImageDraw

SIZE = (960, 640)
SCALE = 4  # supersampling factor
OUTER = 100.0
INNER = 78.0
WEDGE_DEGREES = 25.0  # half-angle of the arc redrawn over a crossing
OUT = Path(__file__).with_name("olympic_rings.png")

# standard Olympic colours; centres a few pixels off the shader's defaults
RINGS = {
    "blue": ((263.0, 277.0), (0, 129, 200)),
    "black": ((478.0, 278.0), (0, 0, 0)),
    "red": ((702.0, 272.0), (238, 51, 78)),
    "yellow": ((367.0, 363.0), (252, 177, 49)),
    "green": ((593.0, 367.0), (0, 166, 81)),
}
TOP = ("blue", "black", "red")
BOTTOM = ("yellow", "green")
LINKS = [("blue", "yellow"), ("black", "yellow"), ("black", "green"), ("red", "green")]


def _disk(center, radius) -> Image.Image:
    """A supersampled 8-bit mask of a filled disk (centre and radius in target pixels)."""
    mask = Image.new("L", (SIZE[0] * SCALE, SIZE[1] * SCALE), 0)
    cx, cy = center
    box = [
        SCALE * (cx - radius),
        SCALE * (cy - radius),
        SCALE * (cx + radius),
        SCALE * (cy + radius),
    ]
    ImageDraw.Draw(mask).ellipse(box, fill=255)
    return mask


def _annulus(center) -> Image.Image:
    return ImageChops.subtract(_disk(center, OUTER), _disk(center, INNER))


def _right_crossing(c0, c1, radius) -> tuple[float, float]:
    """Of the two points where circles of `radius` around c0 and c1 cross, the right one."""
    dx, dy = c1[0] - c0[0], c1[1] - c0[1]
    d = math.hypot(dx, dy)
    h = math.sqrt(radius * radius - (d / 2) ** 2)
    mx, my = (c0[0] + c1[0]) / 2, (c0[1] + c1[1]) / 2
    nx, ny = -dy / d, dx / d
    return max((mx + h * nx, my + h * ny), (mx - h * nx, my - h * ny))


def _wedge(center, angle) -> Image.Image:
    """A supersampled pie-slice mask around `angle` (degrees, clockwise from +x, y down)."""
    mask = Image.new("L", (SIZE[0] * SCALE, SIZE[1] * SCALE), 0)
    cx, cy = center
    r = OUTER + 4
    box = [SCALE * (cx - r), SCALE * (cy - r), SCALE * (cx + r), SCALE * (cy + r)]
    ImageDraw.Draw(mask).pieslice(box, angle - WEDGE_DEGREES, angle + WEDGE_DEGREES, fill=255)
    return mask


def draw() -> Image.Image:
    """The 960x640 RGB logo."""
    image = Image.new("RGB", (SIZE[0] * SCALE, SIZE[1] * SCALE), (255, 255, 255))
    for name in TOP + BOTTOM:
        center, color = RINGS[name]
        image.paste(color, mask=_annulus(center))
    for top, bottom in LINKS:  # the top ring passes over at the right crossing
        center, color = RINGS[top]
        px, py = _right_crossing(center, RINGS[bottom][0], (OUTER + INNER) / 2)
        angle = math.degrees(math.atan2(py - center[1], px - center[0]))
        mask = ImageChops.multiply(_annulus(center), _wedge(center, angle))
        image.paste(color, mask=mask)
    return image.resize(SIZE, Image.Resampling.LANCZOS)


def main(argv=None) -> Path:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT, help=f"PNG to write (default {OUT})")
    args = parser.parse_args(argv)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    draw().save(args.out, optimize=True)
    return args.out


if __name__ == "__main__":
    main()
