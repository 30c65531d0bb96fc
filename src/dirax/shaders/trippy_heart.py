"""The `trippy_heart` shader: an iterated plane fractal with a heart orbit trap (ch. 6, spec §10).

A built-in program on top of the pipeline, the chapter's "Trippy Heart" kind of shader (an
iterative fractal on a plane with a periodic time parameter), written from the math here, not
from the Shadertoy original. Each pixel's point z = u + iv of the plane is iterated ITERATIONS times
under the Julia map

    z <- z² + k(time),      k = R·e^{i·(a0 + 0.2·time)}  (R = 0.7885: connected, spiralling sets),

and, as in `mandelbrot`, a `dx.select` keeps the old z once |z|² > 16 (the loop has
terminated). The orbit is trapped by the heart curve

    h(u, v) = (u² + v² − 1)³ − u² v³        (h = 0 on the heart's outline):

the colour is a cosine palette of the smallest |h| along the orbit and of the iteration where
it was reached (a `dx.select` carries both forward, so every iteration computes both sides,
as the chapter's traces do), shaded darker far from the trap. Camera (centre, log₂ zoom) and
time are the parameters the learning application samples (`dirax learn denoise trippy_heart`).
"""

from __future__ import annotations

import math

import dirax as dx

ITERATIONS = 12
WIDTH, HEIGHT = 128, 128
ESCAPE = 16.0  # |z|² past which the orbit has left
K_RADIUS = 0.7885  # |k|: the Julia sets along this circle are connected and spiral
K_ANGLE = 2.3  # k's angle at time 0 (radians)


def heart(u, v):
    """(u² + v² − 1)³ − u² v³: negative inside the heart, zero on its outline."""
    a = u * u + v * v - 1.0
    return a * a * a - u * u * v * v * v


@dx.program(
    params={
        "cx": dx.param(0.0, lo=-0.6, hi=0.6),
        "cy": dx.param(0.0, lo=-0.6, hi=0.6),
        # log2 of the width of the view in the plane
        "zoom": dx.param(1.8, lo=-0.5, hi=2.0),
        "time": dx.param(0.0, lo=0.0, hi=31.5),
    },
    axes=("x", "y"),
    size=(WIDTH, HEIGHT),
)
def trippy_heart(x, y, p):
    """ITERATIONS Julia steps z <- z² + k(time); coloured by the orbit's closest approach to
    the heart curve. Axes x, y in pixels (y down); the view is 2**zoom wide at (cx, cy)."""
    span = dx.exp(p.zoom * math.log(2.0)) / WIDTH
    u = p.cx + (x - 0.5 * WIDTH) * span
    v = p.cy - (y - 0.5 * HEIGHT) * span
    angle = K_ANGLE + 0.2 * p.time
    k_u, k_v = K_RADIUS * dx.cos(angle), K_RADIUS * dx.sin(angle)
    trap, when = dx.abs(heart(2.0 * u, 2.0 * v)), 0.0
    for i in range(ITERATIONS):
        escaped = u * u + v * v > ESCAPE
        u, v = (
            dx.select(escaped, u, u * u - v * v + k_u),
            dx.select(escaped, v, 2.0 * u * v + k_v),
        )
        distance = dx.abs(heart(2.0 * u, 2.0 * v))
        closer = distance < trap
        trap = dx.select(closer, distance, trap)
        when = dx.select(closer, float(i + 1), when)
    glow = dx.exp(-4.0 * dx.sqrt(trap))
    phase = 0.08 * when + 0.3 * glow + 0.05 * p.time
    rgb = [glow * (0.5 + 0.5 * dx.cos(6.2831853 * (phase + s))) for s in (0.0, 0.25, 0.5)]
    return dx.vec3(*rgb)
