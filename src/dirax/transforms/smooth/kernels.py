"""Table 5.1 as IR: the bandlimited f (mean) and f² (through the variance) of univariate ops.

Part of the smoothing transform (`transforms.smooth`); the rules in `rules.py` call these.
Every kernel takes the input's statistics and returns `Moments(mean, var)` of f(X) as nodes
of the output graph:

- Gaussian kernels `g_*(ctx, x, v)`: X ~ N(x, v). Closed forms (spec §3, Table 5.1).
- Box kernels `b_*(ctx, x, h)`: X ~ U[x - h, x + h], h = √3 σ (std σ). Written as
  (F(x + h) - F(x - h)) / 2h with F an antiderivative, and f(x) + h² f''(x) / 6 (the Taylor
  limit) when h is below SMALL_H of the function's scale, so h -> 0 gives f(x) exactly and
  float32 never divides a cancelled difference by a tiny h.
- Compact support near undefined points (§2.4): `truncated_h` shrinks h to min(h, λ r), r the
  distance to the nearest undefined point, λ = 0.5; the kernel never reaches it.
- The periodic machinery (§3.2, Eqs. 5.23-5.26, box and tent) and fract/floor with the
  fract truncation of §2.4 (T₁ = 1/4, T₂ = 1/2, a linear blend between).

Erratum notes (spec §8): the x^p box row divides by √12 σ (p + 1); ⌊x⌋² uses the integral of
floor², which equals the corrected row; Eq. 5.26 is a tent of half-width √6 σ.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from dirax.ir.node import Node
from dirax.ir.ops import Op
from dirax.transforms.smooth.context import TINY, SmoothContext

LAMBDA = 0.5  # §2.4: h -> min(h, λ r)
SMALL_H = 0.02  # below this fraction of the scale a box kernel takes its Taylor limit
FRACT_T1, FRACT_T2 = 0.25, 0.5  # §2.4 fract truncation: full below T1, none above T2
SQRT3 = math.sqrt(3.0)
BETA_GROUP = 3  # factors of the Beta moments multiplied before one division
MOMENT_CAP = 1e30  # second moments of the Beta power rule are capped here (float32 max ~3e38)


@dataclass(frozen=True)
class Moments:
    mean: Node
    var: Node


def _second_to_var(ctx: SmoothContext, mean: Node, second: Node) -> Moments:
    return Moments(mean, ctx.nonneg(ctx.sub(second, ctx.sq(mean))))


def box_average(ctx, antiderivative, x, h, taylor, scale) -> Node:
    """(F(x + h) - F(x - h)) / 2h, or `taylor` when h < SMALL_H * scale."""
    small = ctx.f(Op.LE, h, ctx.mul(ctx.const(SMALL_H), scale))
    hs = ctx.where(small, ctx.const(1.0), h)  # never divide by the small h
    diff = ctx.sub(antiderivative(ctx.add(x, hs)), antiderivative(ctx.sub(x, hs)))
    return ctx.where(small, taylor, ctx.div(diff, ctx.mul(ctx.const(2.0), hs)))


def truncated_h(ctx, h: Node, distance: Node) -> Node:
    """§2.4: the half-width shrunk so the support stays λ r away from an undefined point."""
    return ctx.minimum(h, ctx.mul(ctx.const(LAMBDA), distance))


# --- polynomials (§3.1) ------------------------------------------------------------------------
# E[X^n] = He_n^[-σ²](μ) = Σ_k n! / ((n - 2k)! k! 2^k) μ^(n-2k) σ^(2k)   (Eq. 5.21, α = -σ²)
def hermite_moment(ctx, x: Node, v: Node, n: int) -> Node:
    total = ctx.const(0.0)
    for k in range(n // 2 + 1):
        c = math.factorial(n) / (math.factorial(n - 2 * k) * math.factorial(k) * 2**k)
        term = ctx.mul(ctx.const(c), _ipow(ctx, v, k))
        total = ctx.add(total, ctx.mul(term, _ipow(ctx, x, n - 2 * k)))
    return total


def _ipow(ctx, x: Node, n: int) -> Node:
    out = ctx.const(1.0)
    for _ in range(n):
        out = ctx.mul(out, x)
    return out


def g_power(ctx, x, v, n: int) -> Moments:
    if n == 2:  # Var(X²) = 4 μ² σ² + 2 σ⁴, written without cancellation
        mean = ctx.add(ctx.sq(x), v)
        var = ctx.add(
            ctx.mul(ctx.const(4.0), ctx.mul(ctx.sq(x), v)), ctx.mul(ctx.const(2.0), ctx.sq(v))
        )
        return Moments(mean, var)
    return _second_to_var(ctx, hermite_moment(ctx, x, v, n), hermite_moment(ctx, x, v, 2 * n))


# E[(x + U)^n], U ~ U[-h, h]: Σ_k C(n, k) x^(n-k) E[U^k], E[U^k] = h^k / (k + 1) for even k
def box_poly_moment(ctx, x, h, n: int) -> Node:
    total = ctx.const(0.0)
    for k in range(0, n + 1, 2):
        c = math.comb(n, k) / (k + 1)
        total = ctx.add(
            total, ctx.mul(ctx.const(c), ctx.mul(_ipow(ctx, h, k), _ipow(ctx, x, n - k)))
        )
    return total


# x^p over the box: F(u) = u^(p+1) / (p + 1) (log|u| for p = -1); Taylor x^p + h² p(p-1) x^(p-2)/6
def box_power_mean(ctx, x, h, p: float) -> Node:
    if p >= 0 and float(p).is_integer():
        return box_poly_moment(ctx, x, h, int(p))
    return box_power_by_antiderivative(ctx, x, h, p)


def box_power_by_antiderivative(ctx, x, h, p: float) -> Node:
    """E[X^p], X ~ U[x - h, x + h], through F(u) = u^(p+1) / (p + 1); needs x - h >= 0 unless
    p is an integer (or -1)."""
    if p == -1.0:

        def anti(u):
            return ctx.f(Op.LOG, ctx.f(Op.ABS, u))
    else:

        def anti(u):
            return ctx.mul(ctx.const(1.0 / (p + 1.0)), ctx.f(Op.POW, u, ctx.const(p + 1.0)))

    fx = ctx.f(Op.POW, x, ctx.const(p))
    curv = ctx.mul(ctx.const(p * (p - 1.0)), ctx.f(Op.POW, x, ctx.const(p - 2.0)))
    taylor = ctx.add(fx, ctx.mul(ctx.mul(ctx.const(1.0 / 6.0), ctx.sq(h)), curv))
    # and the h^4 f^(4) / 120 term: high powers have large fourth derivatives
    c4 = p * (p - 1.0) * (p - 2.0) * (p - 3.0) / 120.0
    fourth = ctx.mul(ctx.const(c4), ctx.f(Op.POW, x, ctx.const(p - 4.0)))
    taylor = ctx.add(taylor, ctx.mul(ctx.sq(ctx.sq(h)), fourth))
    taylor = ctx.where(ctx.lt(ctx.const(0.0), h), taylor, fx)  # h = 0 at x = 0: no 0 * inf
    return box_average(ctx, anti, x, h, taylor, ctx.f(Op.ABS, x))


# x^p (integer p >= 3) of X known to lie in [0, hi]: X / hi as a Beta(α, β) variable with the
# same mean m and variance v (α + β = m (1 - m) / v - 1, α = m (α + β)), whose moments are
# E[Y^p] = Π_{k<p} (α + k) / (α + β + k). A Gaussian's tails outside the range dominate E[X^p]
# for large p (Phong's (r·v)^50 of a clamped cosine averaged to ~1e27); the Beta stays within
# [0, hi^p], keeps the mass a clamp piles up at the ends (small α, β), and tends to the
# Gaussian for narrow kernels (large α, β). Each group of factors carries its hi^step, so the
# running product E[X^k] <= hi^k overflows only where the moment itself does (hi > 1); the
# moments are capped at MOMENT_CAP so that an overflow never becomes inf - inf = NaN.
def b_power_on_range(ctx, x, v, p: int, hi: float) -> Moments:
    eps = 1e-6
    m = ctx.minimum(
        ctx.maximum(ctx.mul(x, ctx.const(1.0 / hi)), ctx.const(eps)), ctx.const(1 - eps)
    )
    spread = ctx.mul(m, ctx.sub(ctx.const(1.0), m))  # the largest variance of a mean-m variable
    vy = ctx.minimum(ctx.mul(v, ctx.const(1.0 / (hi * hi))), ctx.mul(ctx.const(0.999), spread))
    total = ctx.sub(ctx.div(spread, ctx.maximum(vy, ctx.const(TINY))), ctx.const(1.0))
    alpha = ctx.mul(m, total)
    # E[X^j] = hi^j E[Y^j] for j = p and 2p; the factors go three at a time (one division per
    # group: the group products stay below float32's range, as α + β <= 1 / TINY)
    moments, running, k = {}, ctx.const(1.0), 0
    while k < 2 * p:
        step = min(BETA_GROUP, (p if k < p else 2 * p) - k)
        num, den = ctx.const(float(hi) ** step), ctx.const(1.0)
        for j in range(k, k + step):
            num = ctx.mul(num, ctx.add(alpha, ctx.const(j)))
            den = ctx.mul(den, ctx.add(total, ctx.const(j)))
        running = ctx.mul(running, ctx.div(num, den))
        k += step
        moments[k] = running
    mean = ctx.minimum(moments[p], ctx.const(MOMENT_CAP**0.5))
    second = ctx.minimum(moments[2 * p], ctx.const(MOMENT_CAP))
    return _second_to_var(ctx, mean, second)


def b_power(ctx, x, h, p: float) -> Moments:
    return _second_to_var(ctx, box_power_mean(ctx, x, h, p), box_power_mean(ctx, x, h, 2.0 * p))


# sqrt as the box row of x^(1/2), on max(x, 0): a mean that smoothing pushed just below 0 (as in
# sqrt(1 - u²) near |u| = 1) gives 0, not NaN; the support never reaches below 0
def b_sqrt(ctx, x, h) -> Moments:
    return b_power(ctx, ctx.maximum(x, ctx.const(0.0)), h, 0.5)


def sqrt_distance(ctx, x) -> Node:
    return ctx.maximum(x, ctx.const(0.0))


def power_distance(ctx, x, p: float) -> Node | None:
    """Distance to the undefined point 0 of x^p (None: defined everywhere)."""
    if p >= 0 and float(p).is_integer():
        return None
    return ctx.f(Op.ABS, x)


# --- exp, log ----------------------------------------------------------------------------------
# Gaussian: E[e^X] = e^(μ + σ²/2), E[e^2X] = e^(2μ + 2σ²)
def g_exp(ctx, x, v) -> Moments:
    mean = ctx.f(Op.EXP, ctx.add(x, ctx.mul(ctx.const(0.5), v)))
    # Var = e^(2μ + σ²) (e^σ² - 1)
    spread = ctx.sub(ctx.f(Op.EXP, v), ctx.const(1.0))
    return Moments(mean, ctx.mul(ctx.f(Op.EXP, ctx.add(ctx.mul(ctx.const(2.0), x), v)), spread))


def _sinhc(ctx, h):  # sinh(h) / h, with its series below h = 1e-2
    small = ctx.lt(h, ctx.const(1e-2))
    hs = ctx.where(small, ctx.const(1.0), h)
    exact = ctx.div(
        ctx.mul(ctx.const(0.5), ctx.sub(ctx.f(Op.EXP, hs), ctx.f(Op.EXP, ctx.neg(hs)))), hs
    )
    h2 = ctx.sq(h)
    series = ctx.add(
        ctx.const(1.0), ctx.mul(h2, ctx.add(ctx.const(1 / 6), ctx.mul(h2, ctx.const(1 / 120))))
    )
    return ctx.where(small, series, exact)


def _sinc(ctx, h):  # sin(h) / h, with its series below h = 1e-2
    small = ctx.lt(h, ctx.const(1e-2))
    hs = ctx.where(small, ctx.const(1.0), h)
    h2 = ctx.sq(h)
    series = ctx.sub(
        ctx.const(1.0), ctx.mul(h2, ctx.sub(ctx.const(1 / 6), ctx.mul(h2, ctx.const(1 / 120))))
    )
    return ctx.where(small, series, ctx.div(ctx.f(Op.SIN, hs), hs))


# Box: E[e^X] = e^x sinh(h) / h, E[e^2X] = e^2x sinh(2h) / 2h
def b_exp(ctx, x, h) -> Moments:
    mean = ctx.mul(ctx.f(Op.EXP, x), _sinhc(ctx, h))
    second = ctx.mul(
        ctx.f(Op.EXP, ctx.mul(ctx.const(2.0), x)), _sinhc(ctx, ctx.mul(ctx.const(2.0), h))
    )
    return _second_to_var(ctx, mean, second)


# Box: F = u log u - u; ∫ log² = u (log² u - 2 log u + 2)
def b_log(ctx, x, h) -> Moments:
    def anti(u):
        return ctx.mul(u, ctx.sub(ctx.f(Op.LOG, u), ctx.const(1.0)))

    def anti2(u):
        lg = ctx.f(Op.LOG, u)
        return ctx.mul(u, ctx.add(ctx.sub(ctx.sq(lg), ctx.mul(ctx.const(2.0), lg)), ctx.const(2.0)))

    lx = ctx.f(Op.LOG, x)
    k = ctx.div(ctx.mul(ctx.const(1.0 / 6.0), ctx.sq(h)), ctx.sq(x))  # h² / 6x²
    taylor = ctx.sub(lx, k)  # log'' = -1/x²
    taylor2 = ctx.add(ctx.sq(lx), ctx.mul(k, ctx.sub(ctx.const(2.0), ctx.mul(ctx.const(2.0), lx))))
    scale = ctx.f(Op.ABS, x)
    return _second_to_var(
        ctx,
        box_average(ctx, anti, x, h, taylor, scale),
        box_average(ctx, anti2, x, h, taylor2, scale),
    )


# --- trigonometry ------------------------------------------------------------------------------
# Gaussian: E[sin X] = sin μ e^(-σ²/2); E[sin² X] = 1/2 - cos(2μ) e^(-2σ²) / 2 (cos: + and cos)
def _g_trig(ctx, x, v, op: Op, sign: float) -> Moments:
    mean = ctx.mul(ctx.f(op, x), ctx.f(Op.EXP, ctx.mul(ctx.const(-0.5), v)))
    c2 = ctx.mul(
        ctx.f(Op.COS, ctx.mul(ctx.const(2.0), x)), ctx.f(Op.EXP, ctx.mul(ctx.const(-2.0), v))
    )
    second = ctx.add(ctx.const(0.5), ctx.mul(ctx.const(0.5 * sign), c2))
    return _second_to_var(ctx, mean, second)


def g_sin(ctx, x, v) -> Moments:
    return _g_trig(ctx, x, v, Op.SIN, -1.0)


def g_cos(ctx, x, v) -> Moments:
    return _g_trig(ctx, x, v, Op.COS, 1.0)


# Box: E[sin X] = sin x sinc(h); E[sin² X] = 1/2 - cos(2x) sinc(2h) / 2 (h = √3 σ)
def _b_trig(ctx, x, h, op: Op, sign: float) -> Moments:
    mean = ctx.mul(ctx.f(op, x), _sinc(ctx, h))
    c2 = ctx.mul(ctx.f(Op.COS, ctx.mul(ctx.const(2.0), x)), _sinc(ctx, ctx.mul(ctx.const(2.0), h)))
    return _second_to_var(ctx, mean, ctx.add(ctx.const(0.5), ctx.mul(ctx.const(0.5 * sign), c2)))


def b_sin(ctx, x, h) -> Moments:
    return _b_trig(ctx, x, h, Op.SIN, -1.0)


def b_cos(ctx, x, h) -> Moments:
    return _b_trig(ctx, x, h, Op.COS, 1.0)


# Box: E[tan X] = -(log|cos(x+h)| - log|cos(x-h)|) / 2h; E[tan² X] = (tan(x+h) - tan(x-h)) / 2h - 1
def b_tan(ctx, x, h) -> Moments:
    def anti(u):
        return ctx.neg(ctx.f(Op.LOG, ctx.f(Op.ABS, ctx.f(Op.COS, u))))

    def anti2(u):
        return ctx.sub(ctx.f(Op.TAN, u), u)

    t = ctx.f(Op.TAN, x)
    sec2 = ctx.add(ctx.const(1.0), ctx.sq(t))
    k = ctx.mul(ctx.const(1.0 / 6.0), ctx.sq(h))
    taylor = ctx.add(t, ctx.mul(k, ctx.mul(ctx.const(2.0), ctx.mul(t, sec2))))  # tan'' = 2 t sec²
    # (tan²)'' = 2 sec⁴ + 4 tan² sec²
    curv2 = ctx.add(
        ctx.mul(ctx.const(2.0), ctx.sq(sec2)), ctx.mul(ctx.const(4.0), ctx.mul(ctx.sq(t), sec2))
    )
    taylor2 = ctx.add(ctx.sq(t), ctx.mul(k, curv2))
    scale = tan_distance(ctx, x)  # the Taylor limit must stay far from the poles
    return _second_to_var(
        ctx,
        box_average(ctx, anti, x, h, taylor, scale),
        box_average(ctx, anti2, x, h, taylor2, scale),
    )


def tan_distance(ctx, x) -> Node:
    """Distance from x to the nearest pole (k + 1/2) π of tan."""
    d = ctx.f(Op.FRACT, ctx.sub(ctx.mul(x, ctx.const(1.0 / math.pi)), ctx.const(0.5)))
    return ctx.mul(ctx.const(math.pi), ctx.minimum(d, ctx.sub(ctx.const(1.0), d)))


# --- kinks and steps ---------------------------------------------------------------------------
# Gaussian: E|X| = μ erf(μ / σ√2) + σ √(2/π) e^(-μ²/2σ²); E[X²] = μ² + σ²
def g_abs(ctx, x, v) -> Moments:
    s = ctx.sqrt(v)
    z = ctx.div(x, ctx.safe_sigma(s))
    erf = ctx.sub(ctx.mul(ctx.const(2.0), ctx.phi(z)), ctx.const(1.0))
    mean = ctx.add(ctx.mul(x, erf), ctx.mul(ctx.mul(ctx.const(2.0), s), ctx.pdf(z)))
    return _second_to_var(ctx, mean, ctx.add(ctx.sq(x), v))


# Box: E|X| = |x| if |x| >= h else (x² + h²) / 2h; E[X²] = x² + h²/3
def b_abs(ctx, x, h) -> Moments:
    ax = ctx.f(Op.ABS, x)
    outside = ctx.f(Op.LE, h, ax)
    hs = ctx.safe_sigma(h)
    mean = ctx.where(
        outside, ax, ctx.div(ctx.add(ctx.sq(x), ctx.sq(h)), ctx.mul(ctx.const(2.0), hs))
    )
    return _second_to_var(ctx, mean, ctx.add(ctx.sq(x), ctx.mul(ctx.const(1 / 3), ctx.sq(h))))


# Gaussian: E[H(X)] = Φ(μ / σ) (H(0) = 0, as for a strict comparison at σ = 0); H² = H
def g_step(ctx, x, v) -> Node:
    s = ctx.sqrt(v)
    random = ctx.lt(ctx.const(TINY), s)
    exact = ctx.as_float(ctx.lt(ctx.const(0.0), x))
    return ctx.where(random, ctx.phi(ctx.div(x, ctx.safe_sigma(s))), exact)


# Box: E[H(X)] = clamp(x / 2h + 1/2, 0, 1)
def b_step(ctx, x, h) -> Node:
    inside = ctx.lt(ctx.f(Op.ABS, x), h)
    ramp = ctx.add(ctx.div(x, ctx.mul(ctx.const(2.0), ctx.safe_sigma(h))), ctx.const(0.5))
    return ctx.where(inside, ramp, ctx.as_float(ctx.lt(ctx.const(0.0), x)))


# sign = 2 H - 1 (a.e.): E[sign X] = 2 E[H] - 1, E[sign² X] = 1 when σ > 0
def _sign_from_step(ctx, step: Node, random: Node, x: Node) -> Moments:
    mean = ctx.sub(ctx.mul(ctx.const(2.0), step), ctx.const(1.0))
    mean = ctx.where(random, mean, ctx.f(Op.SIGN, x))
    second = ctx.where(random, ctx.const(1.0), ctx.f(Op.ABS, ctx.f(Op.SIGN, x)))
    return _second_to_var(ctx, mean, second)


def g_sign(ctx, x, v) -> Moments:
    return _sign_from_step(ctx, g_step(ctx, x, v), ctx.lt(ctx.const(TINY), ctx.sqrt(v)), x)


def b_sign(ctx, x, h) -> Moments:
    return _sign_from_step(ctx, b_step(ctx, x, h), ctx.lt(ctx.const(TINY), h), x)


# Gaussian: E[erf X] = erf(μ / √(1 + 2σ²)) (exact). Var by linearisation: erf'(μ)² σ² / (1 + 2σ²)
# (E[erf² X] has no elementary form; documented as an approximation).
def g_erf(ctx, x, v) -> Moments:
    widen = ctx.add(ctx.const(1.0), ctx.mul(ctx.const(2.0), v))
    mean = ctx.f(Op.ERF, ctx.div(x, ctx.sqrt(widen)))
    slope2 = ctx.mul(ctx.const(4.0 / math.pi), ctx.f(Op.EXP, ctx.mul(ctx.const(-2.0), ctx.sq(x))))
    return Moments(mean, ctx.div(ctx.mul(slope2, v), widen))


# --- the periodic machinery (§3.2) -------------------------------------------------------------
@dataclass(frozen=True)
class Periodic:
    """f of period T via F_p(v) = ∫_0^v f, F_p2(v) = ∫_0^v F_p on [0, T) (Eq. 5.22)."""

    period: float
    fp: Callable  # (ctx, v) -> node
    fp2: Callable
    fp_period: float  # F_p(T)
    fp2_period: float  # F_p2(T)


# F(x) = ⌊x/T⌋ F_p(T) + F_p(x - T⌊x/T⌋)   (Eq. 5.23)
def periodic_F(ctx, f: Periodic, x: Node) -> Node:
    q = ctx.f(Op.FLOOR, ctx.mul(x, ctx.const(1.0 / f.period)))
    r = ctx.sub(x, ctx.mul(ctx.const(f.period), q))
    return ctx.add(ctx.mul(q, ctx.const(f.fp_period)), f.fp(ctx, r))


# F₂(x) = F_p(T) (T (q-1) q / 2 + (x - Tq) q) + F_p2(T) q + F_p2(x - Tq), q = ⌊x/T⌋   (Eq. 5.24)
def periodic_F2(ctx, f: Periodic, x: Node) -> Node:
    q = ctx.f(Op.FLOOR, ctx.mul(x, ctx.const(1.0 / f.period)))
    r = ctx.sub(x, ctx.mul(ctx.const(f.period), q))
    tri = ctx.mul(ctx.const(0.5 * f.period), ctx.mul(ctx.sub(q, ctx.const(1.0)), q))
    lin = ctx.mul(ctx.const(f.fp_period), ctx.add(tri, ctx.mul(r, q)))
    return ctx.add(ctx.add(lin, ctx.mul(ctx.const(f.fp2_period), q)), f.fp2(ctx, r))


def _shift_into_period(ctx, f: Periodic, x: Node) -> Node:
    # both kernels are periodic in x: evaluate at x mod T, so F's linear growth never cancels
    return ctx.f(Op.MOD, x, ctx.const(f.period))


# box: (F(x + √3σ) - F(x - √3σ)) / 2√3σ   (Eq. 5.25); h = √3σ
def periodic_box(ctx, f: Periodic, x: Node, h: Node, point: Node) -> Node:
    x = _shift_into_period(ctx, f, x)
    small = ctx.lt(h, ctx.const(1e-4))
    hs = ctx.where(small, ctx.const(1.0), h)
    diff = ctx.sub(periodic_F(ctx, f, ctx.add(x, hs)), periodic_F(ctx, f, ctx.sub(x, hs)))
    return ctx.where(small, point, ctx.div(diff, ctx.mul(ctx.const(2.0), hs)))


# tent of half-width w = √6σ: (F₂(x + w) - 2 F₂(x) + F₂(x - w)) / w²   (Eq. 5.26, w² = 6σ²)
def periodic_tent(ctx, f: Periodic, x: Node, w: Node, point: Node) -> Node:
    x = _shift_into_period(ctx, f, x)
    small = ctx.lt(w, ctx.const(1e-3))
    ws = ctx.where(small, ctx.const(1.0), w)
    up, mid, lo = (periodic_F2(ctx, f, u) for u in (ctx.add(x, ws), x, ctx.sub(x, ws)))
    second = ctx.add(ctx.sub(up, ctx.mul(ctx.const(2.0), mid)), lo)
    return ctx.where(small, point, ctx.div(second, ctx.sq(ws)))


def _cube(ctx, v):
    return ctx.mul(v, ctx.sq(v))


# fract: F_p = v²/2, F_p2 = v³/6 (T = 1); fract²: F_p = v³/3, F_p2 = v⁴/12
FRACT = Periodic(
    1.0,
    lambda c, v: c.mul(c.const(0.5), c.sq(v)),
    lambda c, v: c.mul(c.const(1 / 6), _cube(c, v)),
    0.5,
    1 / 6,
)
FRACT_SQ = Periodic(
    1.0,
    lambda c, v: c.mul(c.const(1 / 3), _cube(c, v)),
    lambda c, v: c.mul(c.const(1 / 12), c.sq(c.sq(v))),
    1 / 3,
    1 / 12,
)


# --- fract and floor over a (possibly truncated) box ------------------------------------------
# ∫_0^t floor = n t - n (n + 1) / 2;  ∫_0^t floor² = (n - 1) n (2n - 1) / 6 + n² t - n³, n = ⌊t⌋
def _floor_integral(ctx, t):
    n = ctx.f(Op.FLOOR, t)
    return ctx.sub(ctx.mul(n, t), ctx.mul(ctx.const(0.5), ctx.mul(n, ctx.add(n, ctx.const(1.0)))))


def _floor_sq_integral(ctx, t):
    n = ctx.f(Op.FLOOR, t)
    one = ctx.const(1.0)
    cubic = ctx.mul(
        ctx.const(1 / 6),
        ctx.mul(ctx.mul(ctx.sub(n, one), n), ctx.sub(ctx.mul(ctx.const(2.0), n), one)),
    )
    return ctx.sub(ctx.add(cubic, ctx.mul(ctx.sq(n), t)), _cube(ctx, n))


def fract_support(ctx, x: Node, h: Node, truncate: bool) -> tuple[Node, Node, Node]:
    """(shift k0 = ⌊x⌋, l, u): the box [x - h, x + h] moved by -k0, after the fract truncation.

    Truncation (§2.4, deterministic): when the support (width 2h) is below T₂ and straddles
    exactly one integer k, keep the side holding the larger share; below T₁ the filter stops at
    k, between T₁ and T₂ the cut end moves linearly back to the original end.
    """
    k0 = ctx.f(Op.FLOOR, x)
    xs = ctx.sub(x, k0)
    lo, hi = ctx.sub(xs, h), ctx.add(xs, h)
    if not truncate:
        return k0, lo, hi
    width = ctx.mul(ctx.const(2.0), h)
    k = ctx.f(Op.FLOOR, hi)
    straddles = ctx.f(Op.AND, ctx.lt(ctx.f(Op.FLOOR, lo), k), ctx.lt(width, ctx.const(FRACT_T2)))
    alpha = ctx.div(ctx.sub(width, ctx.const(FRACT_T1)), ctx.const(FRACT_T2 - FRACT_T1))
    alpha = ctx.minimum(ctx.maximum(alpha, ctx.const(0.0)), ctx.const(1.0))
    left = ctx.f(Op.LE, ctx.mul(ctx.const(0.5), width), ctx.sub(k, lo))  # share of [lo, k] >= 1/2
    cut_hi = ctx.add(k, ctx.mul(alpha, ctx.sub(hi, k)))
    cut_lo = ctx.sub(k, ctx.mul(alpha, ctx.sub(k, lo)))
    new_lo = ctx.where(straddles, ctx.where(left, lo, cut_lo), lo)
    new_hi = ctx.where(straddles, ctx.where(left, cut_hi, hi), hi)
    return k0, new_lo, new_hi


def _interval_average(ctx, anti, lo, hi, point) -> Node:
    span = ctx.sub(hi, lo)
    small = ctx.lt(span, ctx.const(2e-4))
    ss = ctx.where(small, ctx.const(1.0), span)
    return ctx.where(small, point, ctx.div(ctx.sub(anti(hi), anti(lo)), ss))


def b_floor(ctx, x, h, truncate: bool = True) -> Moments:
    k0, lo, hi = fract_support(ctx, x, h, truncate)
    point = ctx.f(Op.FLOOR, ctx.sub(x, k0))
    mean = _interval_average(ctx, lambda t: _floor_integral(ctx, t), lo, hi, point)
    second = _interval_average(ctx, lambda t: _floor_sq_integral(ctx, t), lo, hi, ctx.sq(point))
    var = ctx.nonneg(ctx.sub(second, ctx.sq(mean)))  # shift-invariant: computed near 0
    return Moments(ctx.add(mean, k0), var)


def b_fract(ctx, x, h, truncate: bool = True) -> Moments:
    _, lo, hi = fract_support(ctx, x, h, truncate)
    point = ctx.f(Op.FRACT, x)
    mean = _interval_average(ctx, lambda t: periodic_F(ctx, FRACT, t), lo, hi, point)
    second = _interval_average(ctx, lambda t: periodic_F(ctx, FRACT_SQ, t), lo, hi, ctx.sq(point))
    return _second_to_var(ctx, mean, second)


def box_h(ctx, v: Node) -> Node:
    """The box half-width √3 σ of a variance v."""
    return ctx.mul(ctx.const(SQRT3), ctx.sqrt(v))
