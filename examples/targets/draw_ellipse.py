"""Draw the ellipse target image with Pillow alone (an independent renderer, no dirax).

A fitting target for the `circle` shader that it cannot match exactly: a filled, slightly
rotated ellipse (semi-axes 52 and 44 pixels) in one colour on black, 256x256, antialiased
(drawn as a fine polygon at 4x, downsampled with LANCZOS). The best circle is a compromise
between the two axes, so a fit ends with a small, nonzero error.

    python examples/targets/draw_ellipse.py [--out PATH]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from PIL import Image, ImageDraw

SIZE = (256, 256)
SCALE = 4  # supersampling factor
CENTER = (138.0, 118.0)
SEMI_AXES = (52.0, 44.0)
ANGLE_DEGREES = 20.0  # rotation of the long axis from +x (clockwise on screen, y down)
COLOR = (51, 153, 230)
VERTICES = 720
OUT = Path(__file__).with_name("ellipse.png")


def draw() -> Image.Image:
    """The 256x256 RGB ellipse on black."""
    image = Image.new("RGB", (SIZE[0] * SCALE, SIZE[1] * SCALE), (0, 0, 0))
    a, b = SEMI_AXES
    c, s = math.cos(math.radians(ANGLE_DEGREES)), math.sin(math.radians(ANGLE_DEGREES))
    points = []
    for k in range(VERTICES):
        t = 2 * math.pi * k / VERTICES
        u, v = a * math.cos(t), b * math.sin(t)
        x, y = CENTER[0] + c * u - s * v, CENTER[1] + s * u + c * v
        points.append((SCALE * x, SCALE * y))
    ImageDraw.Draw(image).polygon(points, fill=COLOR)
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
