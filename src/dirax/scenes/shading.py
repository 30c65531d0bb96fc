"""Shading helpers of the benchmark shaders: Phong lighting, a bandlimitable noise, a palette.

Part of `dirax.scenes`, used by `shaders.py` inside a scene's trace (DSL code on `Features`).

The noise (spec §5.1: Bricks uses Gabor noise, whose filtered statistics the chapter does not
give) is a *sparse-spectrum Gabor noise*: a sum of cosines whose frequencies are drawn, once
and with a fixed seed, from the power spectrum of the spec's Gabor noise (K = 1, a = 0.05,
F₀ = 0.05, ω₀ = 0: a Gaussian bump of std a / √(2π) around the frequency (F₀, 0) cycles per
unit), with random phases. Each term is cos(2π f·u + φ) of an (approximately Gaussian)
texture coordinate, which the adaptive Gaussian rule smooths in closed form (E[cos X] =
cos μ e^(-σ²/2)); so bandlimiting it is honest: the noise loses exactly the frequencies the
pixel filter removes, with no rule the transform does not already have.
"""

from __future__ import annotations

import math

import numpy as np

import dirax as dx

AMBIENT = 0.2

# sparse-spectrum Gabor noise: NOISE_TERMS cosines, frequencies ~ N((F0, 0), (a / √(2π))² I)
NOISE_TERMS = 8
NOISE_F0 = 0.05
NOISE_A = 0.05
NOISE_SEED = 5


def _noise_terms() -> tuple[tuple[float, float, float], ...]:
    rng = np.random.default_rng(NOISE_SEED)
    spread = NOISE_A / math.sqrt(2.0 * math.pi)
    freqs = rng.normal(0.0, spread, size=(NOISE_TERMS, 2)) + np.array([NOISE_F0, 0.0])
    phases = rng.uniform(0.0, 2.0 * math.pi, size=NOISE_TERMS)
    return tuple(
        (round(2 * math.pi * fu, 6), round(2 * math.pi * fv, 6), round(ph, 6))
        for (fu, fv), ph in zip(freqs, phases, strict=True)
    )


NOISE = _noise_terms()


def gabor_noise(tex):
    """Zero-mean noise of unit variance (about) over texture coordinates, see the module doc."""
    total = 0.0
    for ku, kv, phase in NOISE:
        total = total + dx.cos(tex.x * ku + tex.y * kv + phase)
    return total * math.sqrt(2.0 / NOISE_TERMS)


def reflect(direction, normal):
    """`direction` mirrored about `normal` (both unit): 2 (n·d) n - d."""
    return normal * (2.0 * dx.dot(normal, direction)) - direction


def phong(f, albedo, specular=0.0, shininess=25.0, normal=None):
    """albedo (ambient + diffuse) + specular highlight (Phong: clamp(r·v, 0, 1)^shininess), all
    darkened by the parallax height field's occlusion."""
    n = f.normal if normal is None else normal
    diffuse = dx.clamp(dx.dot(n, f.light_dir), 0.0, 1.0)
    color = albedo * (AMBIENT + (1.0 - AMBIENT) * diffuse)
    if specular:
        # clamped to [0, 1] (as it is for unit vectors): the smoother then knows the cosine's
        # range and averages its high power over it, not over a Gaussian's tails
        highlight = dx.clamp(dx.dot(reflect(f.light_dir, n), f.viewer_dir), 0.0, 1.0) ** shininess
        color = color + specular * highlight
    return color * f.occlusion


def palette(colors, t):
    """Piecewise-linear interpolation through `colors` (vec3 tuples) for t in [0, 1]: the
    segment index by floor, the blend by fract, the two end colours by chained selects."""
    n = len(colors) - 1
    s = dx.clamp(t, 0.0, 1.0) * (n - 1e-3)
    k = dx.floor(s)
    w = dx.fract(s)
    lo = dx.vec3(*colors[n - 1])
    hi = dx.vec3(*colors[n])
    for i in range(n - 2, -1, -1):  # select the segment's end colours, nearest segment last
        lo = dx.select(k < i + 0.5, dx.vec3(*colors[i]), lo)
        hi = dx.select(k < i + 0.5, dx.vec3(*colors[i + 1]), hi)
    return dx.mix(lo, hi, w)
