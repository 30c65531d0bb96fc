"""Draw the two knot-tying keyframe sequences with Pillow alone (an independent renderer, no
dirax): targets for `dirax fit-sequence rope` (dissertation §3.4.2, Fig. 3.8).

Each sequence ties an overhand knot (a trefoil with two free ends: three crossings, over and
under alternating along the rope). The standing part enters from off-frame; the working end
(the tail) grows frame by frame: it bends, crosses the standing part, goes round, back through
the loop and out. `knot_a/` has 6 frames (an orange rope, the knot lying horizontally),
`knot_b/` 8 frames (a blue rope coming down from the top, the mirror image, i.e. the knot tied
the other way round; each frame a longer prefix of its final path). 480x480 RGB on white,
antialiased (drawn at 4x and downsampled), colours rounded to 32 levels (small files).

The rope is a Catmull-Rom curve through hand-placed points, drawn as a thick dark stroke with
a narrower fill stroke on top (so the dark edge is the only depth cue where the rope crosses
itself, as in the dissertation's thickened strokes). At each crossing found on the curve, the
piece with the larger depth is drawn again through a disk mask, covering the one below.

    python examples/targets/knots/draw_knots.py [--out DIR]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from PIL import Image, ImageChops, ImageDraw

SIZE = (480, 480)
SCALE = 4  # supersampling factor
WIDTH = 40.0  # rope width (px)
EDGE = 6.0  # dark edge band on each side (px)
EDGE_COLOR = (28, 22, 18)
OUT = Path(__file__).resolve().parent
SAMPLES = 24  # curve samples between two consecutive points
LEVELS = 32  # colours per channel after downsampling (keeps the PNGs small)

# (x, y, depth) through which the rope runs, per frame. The standing part starts off-frame.
_STANDING = [(-80.0, 330.0, 0.0), (40.0, 330.0, 0.0), (150.0, 332.0, 0.0)]
KNOT_A = {
    "color": (226, 142, 60),
    "frames": [
        _STANDING + [(260.0, 330.0, 0.0), (350.0, 320.0, 0.0)],
        _STANDING + [(260.0, 330.0, 0.0), (340.0, 312.0, 0.0), (380.0, 250.0, 0.0)],
        _STANDING
        + [(260.0, 330.0, 0.0), (350.0, 315.0, 0.0), (385.0, 240.0, 0.0), (335.0, 170.0, 0.2)],
        _STANDING
        + [(260.0, 330.0, 0.0), (350.0, 318.0, 0.0), (385.0, 240.0, 0.0), (330.0, 165.0, 0.2)]
        + [(245.0, 180.0, 0.4), (200.0, 255.0, 0.6), (185.0, 330.0, 1.0), (175.0, 390.0, 0.6)],
        _STANDING
        + [(260.0, 330.0, 0.0), (350.0, 318.0, 0.0), (385.0, 240.0, 0.0), (330.0, 165.0, 0.2)]
        + [(245.0, 180.0, 0.4), (200.0, 255.0, 0.6), (185.0, 330.0, 1.0), (180.0, 405.0, 0.4)]
        + [(235.0, 440.0, 0.0), (285.0, 400.0, -0.6), (295.0, 320.0, -1.0), (290.0, 250.0, -0.5)],
        _STANDING
        + [(260.0, 330.0, 0.0), (350.0, 318.0, 0.0), (385.0, 240.0, 0.0), (330.0, 165.0, 0.2)]
        + [(245.0, 180.0, 0.4), (200.0, 255.0, 0.6), (185.0, 330.0, 1.0), (180.0, 405.0, 0.4)]
        + [(235.0, 440.0, 0.0), (285.0, 400.0, -0.6), (295.0, 320.0, -1.0), (290.0, 240.0, 0.0)]
        + [(295.0, 160.0, 1.0), (330.0, 80.0, 0.6), (400.0, 40.0, 0.4)],
    ],
}


def _knot_b_path():
    """Knot A's last frame turned to enter from the top, mirrored (so the knot is tied the
    other way round) and shrunk a little about the image centre."""
    out = []
    for x, y, z in KNOT_A["frames"][-1]:
        u, v = 480.0 - y, x  # a quarter turn: the standing part now comes down from the top
        u = 480.0 - u  # mirrored left-right
        out.append((240.0 + 0.92 * (u - 240.0), 250.0 + 0.92 * (v - 240.0), z))
    return out


# knot B grows along its final path: each frame is a longer prefix of it
_PATH_B = _knot_b_path()
KNOT_B = {
    "color": (70, 120, 205),
    "frames": [_PATH_B[:n] for n in (5, 7, 8, 10, 12, 14, 16, 18)],
}
KNOTS = {"knot_a": KNOT_A, "knot_b": KNOT_B}


def catmull_rom(points, samples=SAMPLES):
    """A centripetal-free (uniform) Catmull-Rom curve through `points` (x, y, depth): a dense
    list of (x, y, depth), ends extended by mirroring."""
    pts = [tuple(2 * a - b for a, b in zip(points[0], points[1], strict=True)), *points]
    pts.append(tuple(2 * a - b for a, b in zip(points[-1], points[-2], strict=True)))
    out = []
    for i in range(1, len(pts) - 2):
        p0, p1, p2, p3 = pts[i - 1], pts[i], pts[i + 1], pts[i + 2]
        for s in range(samples):
            t = s / samples
            t2, t3 = t * t, t * t * t
            out.append(
                tuple(
                    0.5
                    * (
                        2 * b
                        + (c - a) * t
                        + (2 * a - 5 * b + 4 * c - d) * t2
                        + (3 * b - a - 3 * c + d) * t3
                    )
                    for a, b, c, d in zip(p0, p1, p2, p3, strict=True)
                )
            )
    out.append(points[-1])
    return out


def _stroke(curve, width) -> Image.Image:
    """A supersampled mask of the curve stroked with `width` (round joints and caps)."""
    mask = Image.new("L", (SIZE[0] * SCALE, SIZE[1] * SCALE), 0)
    draw = ImageDraw.Draw(mask)
    xy = [(SCALE * x, SCALE * y) for x, y, _ in curve]
    w = SCALE * width
    draw.line(xy, fill=255, width=round(w))
    for x, y in xy:  # a disk at every sample: round joints and caps, no gaps between pieces
        draw.ellipse([x - w / 2, y - w / 2, x + w / 2, y + w / 2], fill=255)
    return mask


def _disk(center, radius) -> Image.Image:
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


def _paint(image: Image.Image, curve, color, clip=None) -> None:
    outer, inner = _stroke(curve, WIDTH), _stroke(curve, WIDTH - 2 * EDGE)
    if clip is not None:
        outer, inner = ImageChops.multiply(outer, clip), ImageChops.multiply(inner, clip)
    image.paste(EDGE_COLOR, mask=outer)
    image.paste(color, mask=inner)


def crossings(curve):
    """(point, index of the upper piece, index of the lower piece) where the curve crosses
    itself: pairs of samples far apart along the curve but close in the plane, one per
    crossing (the closest pair of each cluster)."""
    found = []
    gap = int(2.5 * WIDTH / 6)  # samples are ~6 px apart: skip neighbours along the rope
    for i in range(len(curve)):
        for j in range(i + gap, len(curve)):
            (xi, yi, _), (xj, yj, _) = curve[i], curve[j]
            d = math.hypot(xi - xj, yi - yj)
            if d < 6.0:
                found.append((d, i, j))
    found.sort()
    chosen = []
    for d, i, j in found:
        if all(abs(i - a) > gap or abs(j - b) > gap for _, a, b in chosen):
            chosen.append((d, i, j))
    out = []
    for _, i, j in chosen:
        top, bottom = (i, j) if curve[i][2] > curve[j][2] else (j, i)
        out.append((curve[i][:2], top, bottom))
    return out


def draw(points, color) -> Image.Image:
    """One 480x480 RGB frame of a rope through `points` (x, y, depth)."""
    image = Image.new("RGB", (SIZE[0] * SCALE, SIZE[1] * SCALE), (255, 255, 255))
    curve = catmull_rom(points)
    _paint(image, curve, color)
    reach = int(3.0 * WIDTH / 6)
    for point, top, _ in crossings(curve):
        piece = curve[max(0, top - reach) : top + reach + 1]
        _paint(image, piece, color, clip=_disk(point, 1.6 * WIDTH))
    small = image.resize(SIZE, Image.Resampling.LANCZOS)
    step = 256 // LEVELS
    return small.point(lambda v: min(255, step * round(v / step)))


def main(argv=None) -> list[Path]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT, help=f"folder to write (default {OUT})")
    args = parser.parse_args(argv)
    written = []
    for name, knot in KNOTS.items():
        folder = args.out / name
        folder.mkdir(parents=True, exist_ok=True)
        for k, points in enumerate(knot["frames"]):
            path = folder / f"frame_{k:02d}.png"
            draw(points, knot["color"]).save(path, optimize=True)
            written.append(path)
    return written


if __name__ == "__main__":
    main()
