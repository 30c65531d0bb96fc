"""Small programs for the tuner's tests: fast to trace, compile and evaluate."""

from __future__ import annotations

import dirax as dx


@dx.program(params={"time": dx.param(0.5, lo=0.0, hi=1.0)})
def stripes(x, y, p):
    """A receding plane of stripes: aliases towards the top."""
    depth = 300.0 / (y + 4.0)
    s = (x - 32.0) * depth / 40.0 + p.time
    light = dx.fract(s * 0.5) < 0.5
    ring = dx.sin(x * 0.3 + y * y * 0.01)
    return dx.select(light, 0.8, 0.2) * (0.75 + 0.25 * ring)


@dx.program(params={"time": dx.param(0.0, lo=0.0, hi=1.0)})
def colored(x, y, p):
    """A colour checker on a plane with a moving offset: a vec3 program."""
    depth = 200.0 / (y + 3.0)
    u = (x - 24.0) * depth / 30.0 + 2.0 * p.time
    a = dx.fract(u * 0.5) < 0.5
    b = dx.fract(depth * 0.5) < 0.5
    v = dx.select(a, dx.select(b, 0.9, 0.1), dx.select(b, 0.1, 0.9))
    return dx.vec3(v, 0.5 * v + 0.2 * dx.cos(x * 0.2), 1.0 - v)


@dx.program(params={"time": dx.param(0.0, lo=0.0, hi=1.0)})
def tiny(x, y, p):
    """Few expression nodes, so that every variant compiles in a fraction of a second."""
    s = x * (0.3 + 0.02 * y) + p.time
    return dx.select(dx.fract(s) < 0.5, 0.9, 0.1)


@dx.program(params={"k": dx.param(2.0, lo=0.0, hi=4.0)})
def other(x, y, p):
    """A different program with a similar size (for refusals)."""
    return dx.select(dx.sin(x * p.k + y) < 0.0, 0.2, 0.7)
