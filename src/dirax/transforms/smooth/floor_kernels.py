"""Exact Gaussian rows for floor, fract and mod: the convolution itself, not a box stand-in.

Part of the smoothing transform (`transforms.smooth`), beside `kernels.py` (Table 5.1, whose
rows for these ops are box kernels, truncated near the jumps by §2.4). The rule family
"convolve" of `rules.py` reads these. X ~ N(μ, σ²); n₀ = ⌊μ⌋, t = μ - n₀ in [0, 1), and
F = ⌊X⌋ - n₀ (every statistic is computed relative to n₀, so a large μ loses no digits).

Narrow kernels (σ < SPLIT): ⌊x⌋ is a sum of unit steps at the integers, so

    E[F]  = Σ_{j=1..J} Φ((t - j)/σ) - Σ_{j=0..J-1} Φ((-t - j)/σ)
    E[F²] = Σ_{j=1..J} (2j - 1) Φ((t - j)/σ) + Σ_{j=0..J-1} (2j + 1) Φ((-t - j)/σ)

(F² jumps by j² - (j - 1)² = 2j - 1 at the j-th integer). The steps left out are at least
J from μ: each is 0 or 1 to Φ(-J/σ) < Φ(-6.6) ~ 1e-11 for J = 2, σ < 0.3.
For fract = X - ⌊X⌋: E = t - E[F], and Var(fract X) = σ² + Var(F) - 2 Cov(X, F) with
Cov(X, F) = σ² E[F'(X)] = σ Σ_k φ((μ - k)/σ) (Stein's lemma; F' is a comb of deltas).

Wide kernels (σ >= SPLIT): the same convolution through the Fourier series of fract
(Poisson summation), where the erf window would need ~6σ terms. fract(x) = 1/2 -
Σ_n sin(2πnx)/(πn) and fract(x)² = 1/3 + Σ_n [cos(2πnx)/(π²n²) - sin(2πnx)/(πn)]; the
Gaussian multiplies harmonic n by q_n = e^(-2π²n²σ²), so

    E[fract X]  = 1/2 - Σ_{n=1,2} q_n sin(2πnt)/(πn)
    E[fract² X] = 1/3 + Σ_{n=1,2} q_n (cos(2πnt)/(π²n²) - sin(2πnt)/(πn))

and the terms left out are below q_3/3π = e^(-18π²σ²)/3π < 2e-8 for σ >= 0.3. Then
⌊X⌋ = X - fract X: Var(⌊X⌋) = σ² + Var(fract) - 2 Cov(X, fract), Cov(X, fract) =
σ² E[fract'(X)] = σ² (1 - Σ_k φ_σ(μ - k)) = -2σ² Σ_n q_n cos(2πnt).

mod(a, m) for a non-random m is m fract(a / m) (`rules.py`).

A tiling pattern `fract(v) < c` (0 < c < 1) is the indicator ⌊x⌋ - ⌊x - c⌋, so

    P(fract X < c) = E[⌊X⌋] - E[⌊X - c⌋]

exactly (`g_fract_below`), where the statistics of fract X followed by a Gaussian step would
treat fract X, bimodal next to a seam, as Gaussian.
"""

from __future__ import annotations

import math

from dirax.ir.node import Node
from dirax.ir.ops import Op
from dirax.transforms.smooth.context import TINY, SmoothContext
from dirax.transforms.smooth.kernels import Moments

SPLIT = 0.3  # σ below this: the erf sum; at or above: the Fourier series
WINDOW = 2  # integers on each side of μ in the erf sum
HARMONICS = 2  # Fourier terms of the wide regime
TWO_PI = 2.0 * math.pi


def _narrow(ctx: SmoothContext, t: Node, s: Node) -> tuple[Node, Node, Node]:
    """(E[F], Var(F), Cov(X, F)) by the erf sum over the steps within WINDOW of μ."""
    inv = ctx.div(ctx.const(1.0), ctx.safe_sigma(s))
    mean = second = density = ctx.const(0.0)
    for j in range(1, WINDOW + 1):  # the steps above n₀: at n₀ + j
        z = ctx.mul(ctx.sub(t, ctx.const(float(j))), inv)
        p = ctx.phi(z)
        mean = ctx.add(mean, p)
        second = ctx.add(second, ctx.mul(ctx.const(2.0 * j - 1.0), p))
        density = ctx.add(density, ctx.pdf(z))
    for j in range(WINDOW):  # the steps at or below n₀: at n₀ - j
        z = ctx.mul(ctx.neg(ctx.add(t, ctx.const(float(j)))), inv)
        p = ctx.phi(z)
        mean = ctx.sub(mean, p)
        second = ctx.add(second, ctx.mul(ctx.const(2.0 * j + 1.0), p))
        density = ctx.add(density, ctx.pdf(z))
    var = ctx.nonneg(ctx.sub(second, ctx.sq(mean)))
    return mean, var, ctx.mul(s, density)


def _wide(ctx: SmoothContext, t: Node, v: Node) -> tuple[Node, Node, Node]:
    """(E[fract X], Var(fract X), Cov(X, fract X)) by the first HARMONICS Fourier terms."""
    q1 = ctx.f(Op.EXP, ctx.mul(ctx.const(-2.0 * math.pi**2), v))
    angle = ctx.mul(ctx.const(TWO_PI), t)
    s1, c1 = ctx.f(Op.SIN, angle), ctx.f(Op.COS, angle)
    harmonics = [(q1, s1, c1)]
    if HARMONICS >= 2:  # sin 2a = 2 sin a cos a, cos 2a = 1 - 2 sin² a, q_2 = q_1⁴
        s2 = ctx.mul(ctx.const(2.0), ctx.mul(s1, c1))
        c2 = ctx.sub(ctx.const(1.0), ctx.mul(ctx.const(2.0), ctx.sq(s1)))
        harmonics.append((ctx.sq(ctx.sq(q1)), s2, c2))
    mean, second, comb = ctx.const(0.5), ctx.const(1.0 / 3.0), ctx.const(0.0)
    for n, (q, sn, cn) in enumerate(harmonics, start=1):
        qs = ctx.mul(q, sn)
        mean = ctx.sub(mean, ctx.mul(ctx.const(1.0 / (math.pi * n)), qs))
        second = ctx.add(second, ctx.mul(ctx.const(1.0 / (math.pi * n) ** 2), ctx.mul(q, cn)))
        second = ctx.sub(second, ctx.mul(ctx.const(1.0 / (math.pi * n)), qs))
        comb = ctx.add(comb, ctx.mul(q, cn))
    var = ctx.nonneg(ctx.sub(second, ctx.sq(mean)))
    return mean, var, ctx.mul(ctx.const(-2.0), ctx.mul(v, comb))


def _parts(ctx: SmoothContext, x: Node, v: Node):
    n0 = ctx.f(Op.FLOOR, x)
    t = ctx.sub(x, n0)
    s = ctx.sqrt(v)
    return n0, t, s, ctx.lt(s, ctx.const(SPLIT)), ctx.lt(ctx.const(TINY), s)


# E[⌊X⌋] = n₀ + E[F] (narrow) or μ - E[fract X] (wide); Var as in the module docstring
def g_floor(ctx: SmoothContext, x: Node, v: Node) -> Moments:
    n0, t, s, narrow, random = _parts(ctx, x, v)
    f_mean, f_var, _ = _narrow(ctx, t, s)
    w_mean, w_var, w_cov = _wide(ctx, t, v)
    wide_var = ctx.nonneg(ctx.sub(ctx.add(v, w_var), ctx.mul(ctx.const(2.0), w_cov)))
    mean = ctx.where(narrow, ctx.add(n0, f_mean), ctx.sub(x, w_mean))
    var = ctx.where(narrow, f_var, wide_var)
    return Moments(ctx.where(random, mean, n0), ctx.where(random, var, ctx.const(0.0)))


# E[fract X] = t - E[F] (narrow) or the Fourier mean (wide)
def g_fract(ctx: SmoothContext, x: Node, v: Node) -> Moments:
    _, t, s, narrow, random = _parts(ctx, x, v)
    f_mean, f_var, f_cov = _narrow(ctx, t, s)
    w_mean, w_var, _ = _wide(ctx, t, v)
    narrow_var = ctx.nonneg(ctx.sub(ctx.add(v, f_var), ctx.mul(ctx.const(2.0), f_cov)))
    mean = ctx.where(narrow, ctx.sub(t, f_mean), w_mean)
    var = ctx.where(narrow, narrow_var, w_var)
    return Moments(ctx.where(random, mean, t), ctx.where(random, var, ctx.const(0.0)))


# P(fract X < c) = E⌊X⌋ - E⌊X - c⌋ for 0 < c < 1 (the indicator is ⌊x⌋ - ⌊x - c⌋)
def g_fract_below(ctx: SmoothContext, x: Node, v: Node, c: float) -> Node:
    upper = g_floor(ctx, x, v).mean
    lower = g_floor(ctx, ctx.sub(x, ctx.const(c)), v).mean
    p = ctx.sub(upper, lower)
    return ctx.minimum(ctx.maximum(p, ctx.const(0.0)), ctx.const(1.0))
