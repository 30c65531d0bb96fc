"""The `mandelbrot` shader: the escape-time fractal of ch. 6 (§6.5.1, spec §10), a built-in.

A bounded loop written as unrolled Python iterations: each iteration computes z² + c, and a
`dx.select` keeps the old z once |z|² > 4 (the loop has terminated), so unused iterations
carry the final computed value forward, as the dissertation fills them (§6.5.6). The colour is
a cosine palette of the escape count plus bands of |z|² mod 4, shifted by the periodic `time`
parameter; points that never escape are black. The camera (centre, zoom) and `time` are the
parameters the learning application samples (`dirax learn denoise mandelbrot`).
"""

from __future__ import annotations

import math

import dirax as dx

ITERATIONS = 20  # the chapter's 20-iteration loop (spec §10)
WIDTH, HEIGHT = 128, 128


@dx.program(
    params={
        "cx": dx.param(-0.75, lo=-1.6, hi=0.4),
        "cy": dx.param(0.0, lo=-0.9, hi=0.9),
        # log2 of the width of the view in the complex plane
        "zoom": dx.param(1.3, lo=-3.0, hi=1.6),
        "time": dx.param(0.0, lo=0.0, hi=31.5),
    },
    axes=("x", "y"),
    size=(WIDTH, HEIGHT),
)
def mandelbrot(x, y, p):
    """z <- z² + c for ITERATIONS steps, c the pixel's point; coloured by the escape count.

    Axes x, y in pixels (y down); the view is 2**zoom wide, centred at (cx, cy).
    """
    span = dx.exp(p.zoom * math.log(2.0)) / WIDTH
    c_re = p.cx + (x - 0.5 * WIDTH) * span
    c_im = p.cy - (y - 0.5 * HEIGHT) * span
    z_re, z_im, count = c_re, c_im, 0.0
    for _ in range(ITERATIONS):
        escaped = z_re * z_re + z_im * z_im > 4.0
        next_re = z_re * z_re - z_im * z_im + c_re
        next_im = 2.0 * z_re * z_im + c_im
        z_re = dx.select(escaped, z_re, next_re)
        z_im = dx.select(escaped, z_im, next_im)
        count = count + dx.select(escaped, 0.0, 1.0)
    inside = count > ITERATIONS - 0.5
    band = dx.mod(z_re * z_re + z_im * z_im, 4.0) / 4.0
    phase = 0.15 * count + 0.2 * p.time + 0.5 * band
    rgb = [0.5 + 0.5 * dx.cos(6.2831853 * (phase + shift)) for shift in (0.0, 0.33, 0.67)]
    return dx.vec3(*(dx.select(inside, 0.0, v) for v in rgb))
