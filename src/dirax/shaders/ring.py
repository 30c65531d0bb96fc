"""The `ring` shader: a stroked circle on black. A built-in program, on top of the pipeline.

Two jumps per ring (the inner and the outer edge), both from one comparison |dist - r| < s/2.
"""

from __future__ import annotations

import dirax as dx


@dx.program(
    params={
        "cx": dx.param(128.0, lo=0.0, hi=256.0),
        "cy": dx.param(128.0, lo=0.0, hi=256.0),
        "r": dx.param(80.0, lo=1.0, hi=160.0),
        "stroke": dx.param(16.0, lo=0.5, hi=80.0),
        "color": dx.param((0.2, 0.75, 0.95), lo=0.0, hi=1.0),
    },
    axes=("x", "y"),
)
def ring(x, y, p):
    """A ring of radius r and width `stroke` (pixels) centred at (cx, cy), on black.

    A pixel is lit where |dist - r| < stroke / 2. Axes x, y in pixels, y down; laid out for
    256x256.
    """
    dist = dx.length(dx.vec2(x - p.cx, y - p.cy))
    return dx.select(dx.abs(dist - p.r) < p.stroke * 0.5, p.color, dx.vec3(0.0))
