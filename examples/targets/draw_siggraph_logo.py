"""Draw the SIGGRAPH-style target image with Pillow alone (an independent renderer, no dirax).

A fitting target for the `siggraph_logo` shader: a two-lobed mark on white, 960x960,
antialiased (drawn at 4x, downsampled with LANCZOS). A disk of radius 300 px is cut along a
line through its centre into two halves with a straight gap between them; an elliptical bite
that breaks through the rim turns each half into a "C"; the second half is the first turned by
180 degrees about the centre. Each half is filled in one flat colour (dark blue, light blue).
Close to what the shader draws at its defaults, not the same: the disk a little larger, the cut
turned a little more, the bites a little rounder, and no shading.

    python examples/targets/draw_siggraph_logo.py [--out PATH]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from PIL import Image, ImageChops, ImageDraw

SIZE = (960, 960)
SCALE = 4  # supersampling factor
CENTER = (480.0, 480.0)
RADIUS = 300.0
CUT_DEGREES = 31.0  # the cut's normal, counter-clockwise from +x (screen y up)
GAP = 12.0  # half the width of the gap between the halves
BITE_OFFSET = 205.0  # bite centre's distance from the disk centre, along the cut's normal
BITE_TURN_DEGREES = -22.0  # the bite centre's direction, turned from the cut's normal
BITE_AXES = (140.0, 122.0)
BITE_ANGLE_DEGREES = 18.0
COLORS = ((26, 64, 150), (55, 140, 205))
VERTICES = 720
OUT = Path(__file__).with_name("siggraph_logo.png")


def _screen(x: float, y: float) -> tuple[float, float]:
    """Logo coordinates (y up, origin at the centre) -> supersampled pixel coordinates."""
    return SCALE * (CENTER[0] + x), SCALE * (CENTER[1] - y)


def _half_mask(sign: float) -> Image.Image:
    """The mask of one half: (disk ∩ its side of the cut) minus its bite; sign -1 is the half
    turned by 180 degrees."""
    w, h = SIZE[0] * SCALE, SIZE[1] * SCALE
    c, s = math.cos(math.radians(CUT_DEGREES)), math.sin(math.radians(CUT_DEGREES))
    disk = Image.new("L", (w, h), 0)
    ImageDraw.Draw(disk).ellipse([_screen(-RADIUS, RADIUS), _screen(RADIUS, -RADIUS)], fill=255)
    # the side of the cut: a big polygon beyond the line n.p = GAP (n turned by sign)
    n = (sign * c, sign * s)
    t = (-n[1], n[0])
    far = 4 * RADIUS
    side = [
        (GAP * n[0] + far * t[0], GAP * n[1] + far * t[1]),
        (GAP * n[0] - far * t[0], GAP * n[1] - far * t[1]),
        ((GAP + far) * n[0] - far * t[0], (GAP + far) * n[1] - far * t[1]),
        ((GAP + far) * n[0] + far * t[0], (GAP + far) * n[1] + far * t[1]),
    ]
    half = Image.new("L", (w, h), 0)
    ImageDraw.Draw(half).polygon([_screen(*p) for p in side], fill=255)
    mask = ImageChops.multiply(disk, half)
    turn = math.radians(CUT_DEGREES + BITE_TURN_DEGREES)
    bx, by = sign * BITE_OFFSET * math.cos(turn), sign * BITE_OFFSET * math.sin(turn)
    a, b = BITE_AXES
    ca, sa = math.cos(math.radians(BITE_ANGLE_DEGREES)), math.sin(math.radians(BITE_ANGLE_DEGREES))
    points = []
    for k in range(VERTICES):
        u, v = a * math.cos(2 * math.pi * k / VERTICES), b * math.sin(2 * math.pi * k / VERTICES)
        points.append(_screen(bx + ca * u - sa * v, by + sa * u + ca * v))
    bite = Image.new("L", (w, h), 0)
    ImageDraw.Draw(bite).polygon(points, fill=255)
    return ImageChops.subtract(mask, bite)


def draw() -> Image.Image:
    """The 960x960 RGB mark on white."""
    image = Image.new("RGB", (SIZE[0] * SCALE, SIZE[1] * SCALE), (255, 255, 255))
    for sign, color in zip((1.0, -1.0), COLORS, strict=True):
        image.paste(color, (0, 0), _half_mask(sign))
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
