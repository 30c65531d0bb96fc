"""Draw the Celtic-knot target image with Pillow alone (an independent renderer, no dirax).

A fitting target for the `celtic_knot` shader: a necklace of eight interlaced rings on white,
640x640, each ring a white band with black borders, antialiased (drawn at 4x, downsampled with
LANCZOS). Every ring links both neighbours: it passes over a neighbour at one of their two
crossings and under it at the other. The bottom half of the necklace interlaces one way and the
top half the other, meeting at the leftmost and rightmost rings, which is what a depth that
varies along x alone (the shader's) can produce. The rings are drawn in order, each covering
the ones before, then at every crossing the ring that belongs on top is drawn again through a
small disk mask. The layout is close to the shader's defaults but not identical: the necklace
is turned by 3 degrees and shifted by a few pixels, the rings are a little smaller and the
bands and borders a little wider. Edge pixels are rounded to 16 grey levels.

    python examples/targets/draw_celtic_knot.py [--out PATH]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from PIL import Image, ImageChops, ImageDraw

SIZE = (640, 640)
SCALE = 4  # supersampling factor
CENTER = (322.0, 318.0)  # of the necklace
NECKLACE_RADIUS = 166.0  # ring centres lie on this circle
TURN_DEGREES = 3.0  # ring k sits at TURN + 45 k degrees (clockwise from +x, y down)
N = 8
RADIUS = 102.0  # middle of each band
BAND = 22.0  # band width
BORDER = 5.0  # black border on each side of the band
PATCH = 2.0 * BAND  # radius of the disk redrawn around a crossing
GREY_STEP = 17  # antialiased edges are rounded to 16 grey levels between black and white
OUT = Path(__file__).with_name("celtic_knot.png")
# for the neighbours k, k+1: the ring on top at their outer crossing (the other one is on top
# at the inner crossing); bottom half (k = 0..3) and top half (k = 4..7) interlace oppositely
OUTER_OVER = [0, 1, 2, 3, 5, 6, 7, 0]


def _ring_centers() -> list[tuple[float, float]]:
    return [
        (
            CENTER[0] + NECKLACE_RADIUS * math.cos(math.radians(TURN_DEGREES + 360.0 * k / N)),
            CENTER[1] + NECKLACE_RADIUS * math.sin(math.radians(TURN_DEGREES + 360.0 * k / N)),
        )
        for k in range(N)
    ]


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


def _annulus(center, outer, inner) -> Image.Image:
    return ImageChops.subtract(_disk(center, outer), _disk(center, inner))


def _ring_masks(center) -> tuple[Image.Image, Image.Image]:
    """(whole band, white inside of the band) masks of one ring."""
    band = _annulus(center, RADIUS + BAND / 2, RADIUS - BAND / 2)
    inside = _annulus(center, RADIUS + BAND / 2 - BORDER, RADIUS - BAND / 2 + BORDER)
    return band, inside


def _crossings(c0, c1) -> tuple[tuple[float, float], tuple[float, float]]:
    """(outer, inner): where the middles of two bands cross, farther from CENTER first."""
    dx, dy = c1[0] - c0[0], c1[1] - c0[1]
    d = math.hypot(dx, dy)
    h = math.sqrt(RADIUS * RADIUS - (d / 2) ** 2)
    mx, my = (c0[0] + c1[0]) / 2, (c0[1] + c1[1]) / 2
    points = [(mx - h * dy / d, my + h * dx / d), (mx + h * dy / d, my - h * dx / d)]
    points.sort(key=lambda q: -math.hypot(q[0] - CENTER[0], q[1] - CENTER[1]))
    return points[0], points[1]


def _paint(image: Image.Image, masks, clip=None) -> None:
    """Paint one ring (black band, white inside) onto `image`, optionally inside `clip`."""
    band, inside = masks
    if clip is not None:
        band, inside = ImageChops.multiply(band, clip), ImageChops.multiply(inside, clip)
    image.paste(0, mask=band)
    image.paste(255, mask=inside)


def draw() -> Image.Image:
    """The 640x640 RGB knot."""
    image = Image.new("L", (SIZE[0] * SCALE, SIZE[1] * SCALE), 255)
    centers = _ring_centers()
    masks = [_ring_masks(c) for c in centers]
    for ring in masks:
        _paint(image, ring)
    for k in range(N):
        m = (k + 1) % N
        outer, inner = _crossings(centers[k], centers[m])
        top_outer = OUTER_OVER[k]
        top_inner = m if top_outer == k else k
        for point, top in ((outer, top_outer), (inner, top_inner)):
            _paint(image, masks[top], clip=_disk(point, PATCH))
    small = image.resize(SIZE, Image.Resampling.LANCZOS)
    small = small.point(lambda v: GREY_STEP * round(v / GREY_STEP))  # keeps the PNG small
    return small.convert("RGB")


def main(argv=None) -> Path:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT, help=f"PNG to write (default {OUT})")
    args = parser.parse_args(argv)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    draw().save(args.out, optimize=True)
    return args.out


if __name__ == "__main__":
    main()
