"""The rule tables of the smoothing transform, keyed by `Op`: adaptive Gaussian, Dorn, None.

Part of `transforms.smooth`. A rule maps the `Stat`s (mean, variance) of a node's sources to
the node's `Stat` (spec §2). Three tables, one per rule family:

- `GAUSSIAN_RULES` (§2.1): univariate ops through Table 5.1 (`kernels`: the Gaussian closed
  form when there is one, else the box kernel, truncated near undefined points), binary ops
  by the bivariate-normal moments of Eq. 5.10 with a correlation ρ (§2.1.4), comparisons as
  H(a - b) with a Gaussian CDF, select as the mixture c·a + (1 - c)·b with an independent
  Bernoulli c (whose variance is then exact: c (1 - c) = 0 for an indicator).
- `DORN_RULES` (§2.2, with improvement 1): the same means for functions, plain operations on
  the means of +, -, x, and Dorn's σ rules (sum for +/-, product/quotient for x/÷, |c| σ for a
  constant factor, the average of the non-zero σs otherwise, pass-through for one input).
- `NONE_RULES` (spec §8 item 8): the op evaluated on the means; σ by Dorn's σ rules.
- `CONVOLVE_RULES`: the adaptive Gaussian rules with the exact Gaussian convolution for floor,
  fract and mod (`floor_kernels`: erf sums and their Fourier form) in place of the truncated
  box rows; for fract as a program's output, where the box row's §2.4 truncation (meant for
  fract as a tiling coordinate) leaves the jumps unsmoothed. A tiling test `fract(v) < c`
  gets its exact probability E⌊V⌋ - E⌊V - c⌋ from v's statistics.

Ops in `NO_RULE` (atan2, ==, !=) have no closed form here: the transform samples them by
Monte Carlo and warns. Structural ops (leaves, NEIGHBOR) are handled by the transform itself.
A test checks that every op is in each table, in NO_RULE, or structural.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from dirax.ir.node import Node
from dirax.ir.ops import COMPARISON, LEAF, DType, Op
from dirax.transforms.smooth import floor_kernels as G
from dirax.transforms.smooth import kernels as K
from dirax.transforms.smooth.context import SmoothContext, Stat

NO_RULE = frozenset({Op.ATAN2, Op.EQ, Op.NE})  # sampled by MC, with a warning
STRUCTURAL = LEAF | frozenset({Op.NEIGHBOR})

Kernel = Callable[[SmoothContext, Node, Node], K.Moments]
Distance = Callable[[SmoothContext, Node], Node]
# op -> (Gaussian kernel (ctx, μ, σ²), box kernel (ctx, μ, h), distance to undefined points)
UNIVARIATE: dict[Op, tuple[Kernel | None, Kernel | None, Distance | None]] = {
    Op.SQRT: (None, K.b_sqrt, K.sqrt_distance),
    Op.EXP: (K.g_exp, K.b_exp, None),
    Op.LOG: (None, K.b_log, lambda c, x: c.f(Op.ABS, x)),
    Op.SIN: (K.g_sin, K.b_sin, None),
    Op.COS: (K.g_cos, K.b_cos, None),
    Op.TAN: (None, K.b_tan, K.tan_distance),
    Op.ABS: (K.g_abs, K.b_abs, None),
    Op.SIGN: (K.g_sign, K.b_sign, None),
    Op.ERF: (K.g_erf, None, None),
    Op.FLOOR: (None, K.b_floor, None),
    Op.FRACT: (None, K.b_fract, None),
}


def smooth_univariate(ctx: SmoothContext, op: Op, x: Stat) -> K.Moments:
    """f(X) for X ~ (μ, σ²): Gaussian closed form, else the (truncated) box kernel."""
    gaussian, box, distance = UNIVARIATE[op]
    if gaussian is not None:
        return gaussian(ctx, x.mean, x.var)
    assert box is not None, f"{op.name} has neither a Gaussian nor a box kernel"
    h = K.box_h(ctx, x.var)
    if distance is not None:
        h = K.truncated_h(ctx, h, distance(ctx, x.mean))
    return box(ctx, x.mean, h)


def smooth_power(ctx: SmoothContext, x: Stat, p: float, support=None) -> K.Moments:
    """X^p for a constant p: He_n moments for integers n >= 0, else the truncated box row.
    An integer p >= 3 of an X known to lie in a bounded `support` [lo >= 0, hi] takes a Beta
    distribution on [0, hi] with X's mean and variance instead (`kernels.b_power_on_range`)."""
    if p >= 0 and float(p).is_integer():
        if p == 0:
            return K.Moments(ctx.const(1.0), ctx.const(0.0))
        if p == 1:
            return K.Moments(x.mean, x.var)
        if p >= 3 and support is not None and support[0] >= 0.0 and 0 < support[1] < math.inf:
            return K.b_power_on_range(ctx, x.mean, x.var, int(p), support[1])
        return K.g_power(ctx, x.mean, x.var, int(p))
    h = K.box_h(ctx, x.var)
    distance = K.power_distance(ctx, x.mean, p)  # (never None for the p that reach here)
    if distance is not None:
        h = K.truncated_h(ctx, h, distance)
    return K.b_power(ctx, x.mean, h, p)


def _stat(m: K.Moments) -> Stat:
    return Stat(m.mean, m.var)


def _sd(ctx, s: Stat) -> Node:
    return ctx.sqrt(s.var)


# --- adaptive Gaussian ---------------------------------------------------------------------------
def _g_univariate(ctx, node, s, rho_mode):
    return _stat(smooth_univariate(ctx, node.op, s[0]))


# -X: (-μ, σ²)
def _neg(ctx, node, s, rho_mode):
    return Stat(ctx.neg(s[0].mean), s[0].var)


def _sum_stat(ctx, a: Stat, b: Stat, rho: Node, sign: float) -> Stat:
    # μ = μ_A ± μ_B; σ² = σ_A² + σ_B² ± 2ρ σ_A σ_B   (Eq. 5.10)
    mean = ctx.add(a.mean, b.mean) if sign > 0 else ctx.sub(a.mean, b.mean)
    cross = ctx.mul(ctx.const(2.0 * sign), ctx.mul(rho, ctx.mul(_sd(ctx, a), _sd(ctx, b))))
    return Stat(mean, ctx.nonneg(ctx.add(ctx.add(a.var, b.var), cross)))


def _add(ctx, node, s, rho_mode):
    return _sum_stat(ctx, s[0], s[1], ctx.rho(node, *node.src, rho_mode), 1.0)


def _sub(ctx, node, s, rho_mode):
    return _sum_stat(ctx, s[0], s[1], ctx.rho(node, *node.src, rho_mode), -1.0)


def product_stat(ctx, a: Stat, b: Stat, rho: Node) -> Stat:
    # μ = μ_A μ_B + ρ σ_A σ_B
    # σ² = μ_A² σ_B² + σ_A² μ_B² + 2ρ μ_A μ_B σ_A σ_B + σ_A² σ_B² (1 + ρ²)   (Eq. 5.10, corrected)
    sab = ctx.mul(_sd(ctx, a), _sd(ctx, b))
    mean = ctx.add(ctx.mul(a.mean, b.mean), ctx.mul(rho, sab))
    var = ctx.add(ctx.mul(ctx.sq(a.mean), b.var), ctx.mul(a.var, ctx.sq(b.mean)))
    var = ctx.add(var, ctx.mul(ctx.const(2.0), ctx.mul(rho, ctx.mul(ctx.mul(a.mean, b.mean), sab))))
    var = ctx.add(var, ctx.mul(ctx.mul(a.var, b.var), ctx.add(ctx.const(1.0), ctx.sq(rho))))
    return Stat(mean, ctx.nonneg(var))


def _mul(ctx, node, s, rho_mode):
    if node.src[0] is node.src[1]:  # X·X = X²: the Hermite moments (ρ = 1 exactly)
        return _stat(K.g_power(ctx, s[0].mean, s[0].var, 2))
    return product_stat(ctx, s[0], s[1], ctx.rho(node, *node.src, rho_mode))


def _reciprocal(ctx, b: Stat) -> Stat:
    # 1/X by the box rows x^-1 (mean) and x^-2 (second moment), h <= λ |μ| (§2.4)
    return _stat(smooth_power(ctx, b, -1.0))


# a / b = a · b⁻¹; by a constant: (μ_A / c, σ_A² / c²)
def _div(ctx, node, s, rho_mode):
    a, b = s
    if ctx.is_zero(b.var):
        return Stat(ctx.div(a.mean, b.mean), ctx.div(a.var, ctx.sq(b.mean)))
    rho = ctx.neg(ctx.rho(node, *node.src, rho_mode))  # 1/b falls as b rises
    return product_stat(ctx, a, _reciprocal(ctx, b), rho)


# a^b: constant b -> X^p; constant a = k > 0 -> e^(b log k) (Gaussian, exact); else e^(b log a)
def _pow(ctx, node, s, rho_mode):
    base, expo = node.src
    if expo.op is Op.CONST:
        return _stat(smooth_power(ctx, s[0], float(expo.arg), ctx.ranges.get(base.id)))
    if base.op is Op.CONST and base.arg > 0:
        lk = math.log(base.arg)
        y = Stat(ctx.mul(ctx.const(lk), s[1].mean), ctx.mul(ctx.const(lk * lk), s[1].var))
        return _stat(K.g_exp(ctx, y.mean, y.var))
    log_a = _stat(smooth_univariate(ctx, Op.LOG, s[0]))
    y = product_stat(ctx, log_a, s[1], ctx.rho(node, base, expo, rho_mode))
    return _stat(K.g_exp(ctx, y.mean, y.var))


# max(A, B) for bivariate normal A, B (Clark 1961), θ = σ_{A-B}, α = (μ_A - μ_B) / θ:
#   E[max] = μ_A Φ(α) + μ_B Φ(-α) + θ φ(α)
#   E[max²] = (μ_A² + σ_A²) Φ(α) + (μ_B² + σ_B²) Φ(-α) + (μ_A + μ_B) θ φ(α)
# min(A, B) = -max(-A, -B), i.e. α -> -α and the φ terms negated:
#   E[min] = μ_A Φ(-α) + μ_B Φ(α) - θ φ(α)
#   E[min²] = (μ_A² + σ_A²) Φ(-α) + (μ_B² + σ_B²) Φ(α) - (μ_A + μ_B) θ φ(α)
# (not A + B - max(A, B): for a huge A that cancels to float32 noise, E[min(A, 1)] came out 0)
def _clark(ctx, a: Stat, b: Stat, rho: Node, want_max: bool) -> Stat:
    d = _sum_stat(ctx, a, b, rho, -1.0)
    theta = ctx.sqrt(d.var)
    alpha = ctx.div(d.mean, ctx.safe_sigma(theta))
    pa = ctx.phi(alpha)
    pb = ctx.sub(ctx.const(1.0), pa)
    bump = ctx.mul(theta, ctx.pdf(alpha))
    if not want_max:
        pa, pb, bump = pb, pa, ctx.neg(bump)
    ea2, eb2 = ctx.add(ctx.sq(a.mean), a.var), ctx.add(ctx.sq(b.mean), b.var)
    mx = ctx.add(ctx.add(ctx.mul(a.mean, pa), ctx.mul(b.mean, pb)), bump)
    mx2 = ctx.add(
        ctx.add(ctx.mul(ea2, pa), ctx.mul(eb2, pb)), ctx.mul(ctx.add(a.mean, b.mean), bump)
    )
    return Stat(mx, ctx.nonneg(ctx.sub(mx2, ctx.sq(mx))))


def _max(ctx, node, s, rho_mode):
    return _clark(ctx, s[0], s[1], ctx.rho(node, *node.src, rho_mode), True)


def _min(ctx, node, s, rho_mode):
    return _clark(ctx, s[0], s[1], ctx.rho(node, *node.src, rho_mode), False)


# a % b = b fract(a / b) with b non-random (σ_B taken as 0):
#   μ = μ_B fract^(μ_A/μ_B, σ_A²/μ_B²),  σ² = μ_B² Var(fract)   (Eq. 5.11)
def _mod(ctx, node, s, rho_mode, fract=None):
    a, b = s
    q = Stat(ctx.div(a.mean, b.mean), ctx.div(a.var, ctx.sq(b.mean)))
    m = smooth_univariate(ctx, Op.FRACT, q) if fract is None else fract(ctx, q.mean, q.var)
    return Stat(ctx.mul(b.mean, m.mean), ctx.mul(ctx.sq(b.mean), m.var))


def _difference_for(ctx, node, s, rho_mode) -> Stat:
    """a > b holds iff g = a - b > 0 (and a < b iff g = b - a > 0)."""
    a, b = (s[0], s[1]) if node.op in (Op.GT, Op.GE) else (s[1], s[0])
    ia, ib = node.src if node.op in (Op.GT, Op.GE) else node.src[::-1]
    return _sum_stat(ctx, a, b, ctx.rho(node, ia, ib, rho_mode), -1.0)


# a > b = H(a - b): p = Φ(μ_g / σ_g) (>= and <= smooth the same); H² = H, so σ² = p (1 - p)
def _compare(ctx, node, s, rho_mode):
    g = _difference_for(ctx, node, s, rho_mode)
    return ctx.bernoulli(K.g_step(ctx, g.mean, g.var))


# indicators: A ∧ B = A·B, A ∨ B = A + B - A·B, ¬A = 1 - A; E[A·B] = p_A p_B (independent),
# p_A for identical operands
def _joint(ctx, node, s) -> Node:
    if node.src[0] is node.src[1]:
        return s[0].mean
    return ctx.mul(s[0].mean, s[1].mean)


def _and(ctx, node, s, rho_mode):
    return ctx.bernoulli(_joint(ctx, node, s))


def _or(ctx, node, s, rho_mode):
    both = _joint(ctx, node, s)
    return ctx.bernoulli(ctx.sub(ctx.add(s[0].mean, s[1].mean), both))


def _not(ctx, node, s, rho_mode):
    return ctx.bernoulli(ctx.sub(ctx.const(1.0), s[0].mean))


# select(c, a, b) = c·a + (1 - c)·b with C ~ Bernoulli(p) independent of A, B:
#   μ = p μ_A + (1 - p) μ_B,  σ² = p σ_A² + (1 - p) σ_B² + p (1 - p) (μ_A - μ_B)²
def select_stat(ctx, c: Stat, a: Stat, b: Stat) -> Stat:
    p = c.mean
    q = ctx.sub(ctx.const(1.0), p)
    mean = ctx.add(ctx.mul(p, a.mean), ctx.mul(q, b.mean))
    if a.is_bool:
        return ctx.bernoulli(mean)
    spread = ctx.mul(ctx.mul(p, q), ctx.sq(ctx.sub(a.mean, b.mean)))
    var = ctx.add(ctx.add(ctx.mul(p, a.var), ctx.mul(q, b.var)), spread)
    return Stat(mean, ctx.nonneg(var))


def _select(ctx, node, s, rho_mode):
    return select_stat(ctx, *s)


GAUSSIAN_RULES = {
    **{op: _g_univariate for op in UNIVARIATE},
    Op.NEG: _neg,
    Op.ADD: _add,
    Op.SUB: _sub,
    Op.MUL: _mul,
    Op.DIV: _div,
    Op.POW: _pow,
    Op.MIN: _min,
    Op.MAX: _max,
    Op.MOD: _mod,
    **{op: _compare for op in COMPARISON - NO_RULE},
    Op.AND: _and,
    Op.OR: _or,
    Op.NOT: _not,
    Op.SELECT: _select,
}


# --- adaptive Gaussian with the exact floor / fract / mod rows ----------------------------------
CONVOLVED_OPS = frozenset({Op.FLOOR, Op.FRACT, Op.MOD})


def fract_threshold(node: Node) -> tuple[Node, float, bool] | None:
    """(the fract node, c, whether the comparison holds below c) of `fract(v) < c`, `c <
    fract(v)` and the like (>=, <=; 0 < c < 1), else None."""
    if node.op not in COMPARISON - NO_RULE:
        return None
    a, b = node.src
    fract_first = a.op is Op.FRACT and b.op is Op.CONST
    if not (fract_first or (b.op is Op.FRACT and a.op is Op.CONST)):
        return None
    fract, c = (a, b.arg) if fract_first else (b, a.arg)
    if not 0.0 < float(c) < 1.0:
        return None
    below = (node.op in (Op.LT, Op.LE)) == fract_first  # fract < c, or c > fract
    return fract, float(c), below


def convolves(node: Node) -> bool:
    """Whether the "convolve" rule smooths `node` otherwise than "gaussian" does."""
    return node.op in CONVOLVED_OPS or fract_threshold(node) is not None


def _convolved_floor(ctx, node, s, rho_mode):
    return _stat(G.g_floor(ctx, s[0].mean, s[0].var))


def _convolved_fract(ctx, node, s, rho_mode):
    return _stat(G.g_fract(ctx, s[0].mean, s[0].var))


# mod(a, m) = m fract(a / m), with the exact fract row
def _convolved_mod(ctx, node, s, rho_mode):
    return _mod(ctx, node, s, rho_mode, G.g_fract)


# fract(v) < c: P(fract V < c) = E⌊V⌋ - E⌊V - c⌋ from v's statistics (other comparisons as gaussian)
def _convolved_compare(ctx, node, s, rho_mode):
    pattern = fract_threshold(node)
    if pattern is None:
        return _compare(ctx, node, s, rho_mode)
    fract, c, below = pattern
    v = ctx.stats[fract.src[0].id]
    p = G.g_fract_below(ctx, v.mean, v.var, c)
    return ctx.bernoulli(p if below else ctx.sub(ctx.const(1.0), p))


CONVOLVE_RULES = {
    **GAUSSIAN_RULES,
    Op.FLOOR: _convolved_floor,
    Op.FRACT: _convolved_fract,
    Op.MOD: _convolved_mod,
    **{op: _convolved_compare for op in COMPARISON - NO_RULE},
}


# --- Dorn et al. 2015, improved (§2.2) -----------------------------------------------------------
def dorn_sigma(ctx, node: Node, s: list[Stat]) -> Node:
    """Dorn's σ: sum for ±, product/quotient for x/÷ (|c| σ for a constant factor or divisor),
    the average of the non-zero σs otherwise; one random input passes its σ through."""
    op = node.op
    sds = [_sd(ctx, x) for x in s if not x.is_bool]
    if op in (Op.ADD, Op.SUB):
        return ctx.add(sds[0], sds[1])
    if op is Op.MUL and node.src[0] is not node.src[1]:
        a, b = s
        const_b = ctx.mul(ctx.f(Op.ABS, b.mean), sds[0])
        const_a = ctx.mul(ctx.f(Op.ABS, a.mean), sds[1])
        both = ctx.mul(sds[0], sds[1])
        zero = ctx.const(0.0)
        return ctx.where(
            ctx.f(Op.EQ, sds[1], zero),
            const_b,
            ctx.where(ctx.f(Op.EQ, sds[0], zero), const_a, both),
        )
    if op is Op.DIV:
        a, b = s
        by_const = ctx.div(sds[0], ctx.f(Op.ABS, b.mean))
        if ctx.is_zero(b.var):
            return by_const
        zero = ctx.const(0.0)
        quotient = ctx.div(sds[0], ctx.safe_sigma(sds[1]))
        return ctx.where(ctx.f(Op.EQ, sds[1], zero), by_const, quotient)
    if op is Op.MOD:
        return ctx.div(sds[0], ctx.f(Op.ABS, s[1].mean))
    if len(sds) == 1 or (op is Op.MUL):
        return sds[0]
    if not sds:
        return ctx.const(0.0)
    total, count = ctx.const(0.0), ctx.const(0.0)
    for sd in sds:
        total = ctx.add(total, sd)
        count = ctx.add(count, ctx.as_float(ctx.lt(ctx.const(0.0), sd)))
    return ctx.div(total, ctx.maximum(count, ctx.const(1.0)))


def _dorn_mean(ctx, node, s) -> Node:
    op = node.op
    if op is Op.ADD:
        return ctx.add(s[0].mean, s[1].mean)
    if op is Op.SUB:
        return ctx.sub(s[0].mean, s[1].mean)
    if op is Op.MUL and node.src[0] is not node.src[1]:
        return ctx.mul(s[0].mean, s[1].mean)
    if op in COMPARISON:  # H(a - b) with Dorn's σ_{a-b} = σ_a + σ_b
        a, b = (s[0], s[1]) if op in (Op.GT, Op.GE) else (s[1], s[0])
        sd = ctx.add(_sd(ctx, a), _sd(ctx, b))
        return K.g_step(ctx, ctx.sub(a.mean, b.mean), ctx.sq(sd))
    return GAUSSIAN_RULES[op](ctx, node, s, "zero").mean


# Dorn: μ = f^(μ_X, σ_X²) (Eq. 5.18) with σ from `dorn_sigma`, squared into a variance
def _dorn(ctx, node, s, rho_mode):
    mean = _dorn_mean(ctx, node, s)
    if node.dtype is DType.BOOL:
        return ctx.bernoulli(mean)
    return Stat(mean, ctx.sq(dorn_sigma(ctx, node, s)))


DORN_RULES = {op: _dorn for op in GAUSSIAN_RULES}


# --- None: the op on the means, σ by Dorn's rules (spec §8, item 8) ------------------------------
def _none(ctx, node, s, rho_mode):
    srcs = [ctx.crisp(x) for x in s]
    value = ctx.b.node(node.op, *srcs, arg=node.arg)
    if node.dtype is DType.BOOL:
        return Stat(ctx.as_float(value), ctx.const(0.0), True)
    return Stat(value, ctx.sq(dorn_sigma(ctx, node, s)))


NONE_RULES = {op: _none for op in set(GAUSSIAN_RULES) | NO_RULE}

RULE_TABLES = {
    "gaussian": GAUSSIAN_RULES,
    "convolve": CONVOLVE_RULES,
    "dorn": DORN_RULES,
    "none": NONE_RULES,
}
