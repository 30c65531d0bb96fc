"""The `rectangle` shader: a rotated rectangle on black. A built-in program, on top of the pipeline.

Four half-plane tests combined with `&` (Boolean clauses), so every edge is its own jump.
"""

from __future__ import annotations

import dirax as dx


@dx.program(
    params={
        "cx": dx.param(128.0, lo=0.0, hi=256.0),
        "cy": dx.param(196.0, lo=0.0, hi=256.0),
        "width": dx.param(110.0, lo=1.0, hi=256.0),
        "height": dx.param(130.0, lo=1.0, hi=256.0),
        "angle": dx.param(0.3, lo=-3.1416, hi=3.1416),
        "color": dx.param((0.3, 0.85, 0.45), lo=0.0, hi=1.0),
    },
    axes=("x", "y"),
)
def rectangle(x, y, p):
    """A width x height rectangle standing on its bottom-centre (cx, cy), turned by `angle`.

    `angle` is in radians; positive turns clockwise on screen (y grows downwards). At angle 0
    the rectangle spans x in [cx - width/2, cx + width/2] and y in [cy - height, cy].
    Laid out for 256x256, on black.
    """
    dx_, dy_ = x - p.cx, y - p.cy
    c, s = dx.cos(p.angle), dx.sin(p.angle)
    along = dx_ * c + dy_ * s  # coordinate along the bottom edge
    up = dx_ * s - dy_ * c  # coordinate from the bottom edge towards the top edge
    half = p.width * 0.5
    inside = (along > -half) & (along < half) & (up > 0.0) & (up < p.height)
    return dx.select(inside, p.color, dx.vec3(0.0))
