"""Draw the TF-logo target image with Pillow alone (an independent renderer, no dirax).

A fitting target for the `tf_raycast` shader: a block "TF" logo in the TensorFlow style on
white, 640x640, antialiased (drawn at 4x, downsampled with LANCZOS). Four boxes: a T (top bar
and stem) facing the viewer, whose stem is also the spine of an F facing right (a top bar and
a shorter middle bar running back from it). The boxes are projected orthographically from the
front, the right and above; their visible faces are filled as polygons in a fixed colour per
orientation (front orange, top lighter, right side darker), far boxes first (the order comes
from the axis along which each pair of boxes is separated). The view and the boxes are close to
the shader's defaults but not identical: the bars are a little thinner, the view turned a little
more to the side and tilted a little less.

    python examples/targets/draw_tf_logo.py [--out PATH]
"""

from __future__ import annotations

import argparse
import itertools
import math
from pathlib import Path

from PIL import Image, ImageDraw

SIZE = (640, 640)
SCALE = 4  # supersampling factor
OUT = Path(__file__).with_name("tf_logo.png")

# (min corner, max corner) in world units: x right, y up, z away from the T's front
BOXES = [
    ((-1.45, 1.28, -0.33), (1.45, 1.95, 0.33)),  # T top bar
    ((-0.33, -1.8, -0.33), (0.33, 1.28, 0.33)),  # stem (the T's and the F's)
    ((-0.33, 1.28, 0.33), (0.33, 1.95, 2.4)),  # F top bar, running back from the T's bar
    ((-0.33, -0.52, 0.33), (0.33, 0.06, 1.75)),  # F middle bar
]
YAW, PITCH = -0.78, 0.42  # the view direction, turned about y then tilted down (radians)
UNITS_PER_PIXEL = 0.0087
# colour of a face by its outward normal (axis, sign); the others are never visible here
FACE_COLORS = {
    (2, -1): (230, 125, 25),  # front
    (1, 1): (252, 172, 70),  # top
    (0, 1): (172, 84, 14),  # right side
}


def _basis():
    """(right, up, forward) unit vectors of the view."""
    cy, sy, cp, sp = math.cos(YAW), math.sin(YAW), math.cos(PITCH), math.sin(PITCH)
    return (cy, 0.0, -sy), (sp * sy, cp, sp * cy), (cp * sy, -sp, cp * cy)


def _dot(a, b) -> float:
    return sum(u * v for u, v in zip(a, b, strict=True))


def _corners(box):
    lo, hi = box
    return [
        tuple(hi[i] if bit else lo[i] for i, bit in enumerate(bits))
        for bits in itertools.product((0, 1), repeat=3)
    ]


def _faces(box, forward):
    """(polygon corners in order, colour) of each face of `box` turned towards the viewer."""
    lo, hi = box
    for axis, sign in itertools.product(range(3), (-1, 1)):
        if sign * forward[axis] >= 0:  # faces away
            continue
        u, v = [a for a in range(3) if a != axis]
        corners = []
        for a, b in ((0, 0), (1, 0), (1, 1), (0, 1)):
            point = [0.0, 0.0, 0.0]
            point[axis] = hi[axis] if sign > 0 else lo[axis]
            point[u] = hi[u] if a else lo[u]
            point[v] = hi[v] if b else lo[v]
            corners.append(tuple(point))
        yield corners, FACE_COLORS.get((axis, sign), (128, 128, 128))


def _behind(a, b, forward) -> bool:
    """Whether box a must be painted before box b. Each axis along which they are separated
    (touching counts) says which one is farther; when two axes disagree, no ray meets both
    boxes and the order does not matter."""
    far = near = False
    for axis in range(3):
        below = a[1][axis] <= b[0][axis] + 1e-9  # a on the low side of b
        above = b[1][axis] <= a[0][axis] + 1e-9
        if (below and forward[axis] < 0) or (above and forward[axis] > 0):
            far = True
        if (below and forward[axis] > 0) or (above and forward[axis] < 0):
            near = True
    return far and not near


def _paint_order(forward) -> list[int]:
    order, left = [], list(range(len(BOXES)))
    while left:  # repeatedly take a box nothing left is behind
        k = next(
            i for i in left if not any(_behind(BOXES[j], BOXES[i], forward) for j in left if j != i)
        )
        order.append(k)
        left.remove(k)
    return order


def draw() -> Image.Image:
    """The 640x640 RGB logo."""
    right, up, forward = _basis()
    points = [c for box in BOXES for c in _corners(box)]
    us, vs = [_dot(c, right) for c in points], [_dot(c, up) for c in points]
    mid_u, mid_v = (min(us) + max(us)) / 2, (min(vs) + max(vs)) / 2  # centre the logo

    def project(point):
        x = SIZE[0] / 2 + (_dot(point, right) - mid_u) / UNITS_PER_PIXEL
        y = SIZE[1] / 2 - (_dot(point, up) - mid_v) / UNITS_PER_PIXEL
        return SCALE * x, SCALE * y

    image = Image.new("RGB", (SIZE[0] * SCALE, SIZE[1] * SCALE), (255, 255, 255))
    pen = ImageDraw.Draw(image)
    for k in _paint_order(forward):
        for corners, color in _faces(BOXES[k], forward):
            pen.polygon([project(c) for c in corners], fill=color)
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
