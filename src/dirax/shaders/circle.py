"""The `circle` shader: a filled disk on black. A built-in program, on top of the pipeline.

The simplest discontinuous program: one comparison (dist < r) decides each pixel, so the centre
and the radius are Dirac parameters (they move the edge) and the colour is not.
"""

from __future__ import annotations

import dirax as dx


# init: where a fit draws random initialisations (dissertation §3.4.3, the DVG comparison)
@dx.program(
    params={
        "cx": dx.param(128.0, lo=0.0, hi=256.0, init=(103.0, 153.0)),
        "cy": dx.param(128.0, lo=0.0, hi=256.0, init=(103.0, 153.0)),
        "r": dx.param(72.0, lo=1.0, hi=160.0, init=(15.0, 65.0)),
        "color": dx.param((0.95, 0.55, 0.15), lo=0.0, hi=1.0),
    },
    axes=("x", "y"),
)
def circle(x, y, p):
    """A filled disk of radius r (pixels) centred at (cx, cy), in colour `color`, on black.

    Axes x, y in pixels, y growing downwards; laid out for 256x256.
    """
    dist = dx.length(dx.vec2(x - p.cx, y - p.cy))
    return dx.select(dist < p.r, p.color, dx.vec3(0.0))
