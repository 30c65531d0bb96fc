"""Table 5.1 closed forms (spec T1), the periodic machinery (T2), compact kernels near undefined
points (T6) and the fract truncation (T7), each against quadrature of Eq. 5.1."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

from dirax.transforms.smooth import kernels as K
from tests.transforms.smooth.helpers import box_quad, eval_nodes, gauss_expect, gauss_quad

XS = np.linspace(-5.0, 5.0, 11)
SIGMAS = [0.01, 0.05, 0.1, 0.25, 0.5, 1.0, 2.0]
SQRT3 = math.sqrt(3.0)


def _grid(xs=XS, sigmas=SIGMAS):
    x, s = np.meshgrid(np.asarray(xs, float), np.asarray(sigmas, float))
    return x.ravel(), s.ravel()


def _close(got, want, tol=1e-7):
    got, want = np.asarray(got), np.asarray(want)
    err = np.abs(got - want) / np.maximum(1.0, np.abs(want))
    assert err.max() <= tol, f"max rel err {err.max():.2e} at {np.argmax(err)}"


# name -> (kernel(ctx, x, v), f, kink points or None for Gauss-Hermite)
GAUSSIAN = {
    "sin": (K.g_sin, np.sin, None),
    "cos": (K.g_cos, np.cos, None),
    "exp": (K.g_exp, np.exp, None),
    "x^2": (lambda c, x, v: K.g_power(c, x, v, 2), lambda u: u**2, None),
    "x^3": (lambda c, x, v: K.g_power(c, x, v, 3), lambda u: u**3, None),
    "x^4": (lambda c, x, v: K.g_power(c, x, v, 4), lambda u: u**4, None),
    "x^5": (lambda c, x, v: K.g_power(c, x, v, 5), lambda u: u**5, None),
    "abs": (K.g_abs, abs, [0.0]),
    "sign": (K.g_sign, lambda u: float(np.sign(u)), [0.0]),
}


@pytest.mark.parametrize("name", sorted(GAUSSIAN))
def test_gaussian_closed_forms_match_quadrature(name):
    kernel, f, kinks = GAUSSIAN[name]
    x, s = _grid()
    mean, var = eval_nodes(kernel, x=x, v=s * s)
    want_m, want_2 = [], []
    for xi, si in zip(x, s, strict=True):
        if kinks is None:
            want_m.append(gauss_expect(f, xi, si))
            want_2.append(gauss_expect(lambda u: f(u) ** 2, xi, si))
        else:
            want_m.append(gauss_quad(f, xi, si, kinks))
            want_2.append(gauss_quad(lambda u: f(u) ** 2, xi, si, kinks))
    _close(mean, want_m)
    _close(var + mean**2, want_2, 1e-7 if name != "exp" else 1e-6)


def test_box_step_matches_quadrature():
    x, s = _grid()
    (p,) = eval_nodes(lambda c, x, h: K.b_step(c, x, h), x=x, h=SQRT3 * s)
    step = lambda u: float(u > 0)  # noqa: E731
    want = [box_quad(step, xi, SQRT3 * si, [0.0]) for xi, si in zip(x, s, strict=True)]
    _close(p, want)


def test_gaussian_step_and_erf():
    x, s = _grid()
    (p,) = eval_nodes(lambda c, x, v: K.g_step(c, x, v), x=x, v=s * s)
    want = [gauss_quad(lambda u: float(u > 0), xi, si, [0.0]) for xi, si in zip(x, s, strict=True)]
    _close(p, want)
    mean, _ = eval_nodes(K.g_erf, x=x, v=s * s)
    from scipy.special import erf

    _close(mean, [gauss_expect(erf, xi, si) for xi, si in zip(x, s, strict=True)])


# name -> (kernel(ctx, x, h), f, distance to the undefined points (None: everywhere defined), kinks)
BOX = {
    "x^2.5": (lambda c, x, h: K.b_power(c, x, h, 2.5), lambda u: u**2.5, abs, None),
    "x^-1": (lambda c, x, h: K.b_power(c, x, h, -1.0), lambda u: 1 / u, abs, None),
    "x^-2": (lambda c, x, h: K.b_power(c, x, h, -2.0), lambda u: u**-2, abs, None),
    "x^3": (lambda c, x, h: K.b_power(c, x, h, 3.0), lambda u: u**3, None, None),
    "sqrt": (lambda c, x, h: K.b_power(c, x, h, 0.5), math.sqrt, abs, None),
    "log": (K.b_log, math.log, abs, None),
    "exp": (K.b_exp, math.exp, None, None),
    "sin": (K.b_sin, math.sin, None, None),
    "cos": (K.b_cos, math.cos, None, None),
    "tan": (
        K.b_tan,
        math.tan,
        lambda x: abs((x / math.pi - 0.5) - round(x / math.pi - 0.5)) * math.pi,
        None,
    ),
    "abs": (K.b_abs, abs, None, [0.0]),
    "sign": (K.b_sign, lambda u: float(np.sign(u)), None, [0.0]),
    "fract": (
        lambda c, x, h: K.b_fract(c, x, h, truncate=False),
        lambda u: u - math.floor(u),
        None,
        "int",
    ),
    "floor": (lambda c, x, h: K.b_floor(c, x, h, truncate=False), math.floor, None, "int"),
}


@pytest.mark.parametrize("name", sorted(BOX))
def test_box_closed_forms_match_quadrature(name):
    kernel, f, distance, kinks = BOX[name]
    x, s = _grid()
    h = SQRT3 * s
    mean, var = eval_nodes(kernel, x=x, h=h)
    keep, want_m, want_2 = [], [], []
    for i, (xi, hi) in enumerate(zip(x, h, strict=True)):
        if distance is not None and not (0 < hi < distance(xi)):
            continue  # the support reaches an undefined point (T6's business)
        if name in ("x^2.5", "sqrt", "log") and xi - hi <= 0:
            continue
        pts = list(range(math.floor(xi - hi), math.ceil(xi + hi) + 1)) if kinks == "int" else kinks
        keep.append(i)
        want_m.append(box_quad(f, xi, hi, pts))
        want_2.append(box_quad(lambda u: f(u) ** 2, xi, hi, pts))
    assert len(keep) >= 20
    mean, second = mean[keep], (var + mean**2)[keep]
    tol = 1e-7 if name != "tan" else 1e-6  # tan near its poles: quadrature itself is loose
    _close(mean, want_m, tol)
    _close(second, want_2, tol if name not in ("exp",) else 1e-6)


def test_printed_errata_are_not_implemented():
    # x^p box row: the denominator is √12 σ (p + 1), not √12 σ^(p+1) (which gives 557.12)
    (mean, _) = eval_nodes(lambda c, x, h: K.b_power(c, x, h, 2.5), x=[3.0], h=[SQRT3 * 0.4])
    assert mean[0] == pytest.approx(16.1077, abs=1e-4)
    # ⌊x⌋² with the F difference divided by 2√3σ
    mean, var = eval_nodes(lambda c, x, h: K.b_floor(c, x, h), x=[2.3], h=[SQRT3 * 0.4])
    assert (var + mean**2)[0] == pytest.approx(3.149519, abs=1e-6)


# --- T2: the periodic machinery ------------------------------------------------------------------
def _triangle(u):  # period 2: |(u mod 2) - 1|
    return abs((u % 2.0) - 1.0)


PERIODIC = {
    "fract": (K.FRACT, lambda u: u - math.floor(u), 1.0),
    "sin": (
        K.Periodic(
            2 * math.pi,
            lambda c, v: c.sub(c.const(1.0), c.f(K.Op.COS, v)),
            lambda c, v: c.sub(v, c.f(K.Op.SIN, v)),
            0.0,
            2 * math.pi,
        ),
        math.sin,
        2 * math.pi,
    ),
    "triangle": (
        K.Periodic(
            2.0,
            # on [0, 2): f = 1 - v (v < 1), v - 1 (v >= 1); F_p, F_p2 piecewise
            lambda c, v: c.where(
                c.lt(v, c.const(1.0)),
                c.sub(v, c.mul(c.const(0.5), c.sq(v))),
                c.add(c.const(1.0), c.sub(c.mul(c.const(0.5), c.sq(v)), v)),
            ),
            lambda c, v: c.where(
                c.lt(v, c.const(1.0)),
                c.sub(c.mul(c.const(0.5), c.sq(v)), c.mul(c.const(1 / 6), c.mul(v, c.sq(v)))),
                c.add(
                    c.add(c.const(1 / 3), c.mul(c.const(0.5), c.sub(v, c.const(1.0)))),
                    c.mul(
                        c.const(1 / 6), c.mul(c.sub(v, c.const(1.0)), c.sq(c.sub(v, c.const(1.0))))
                    ),
                ),
            ),
            1.0,
            1.0,
        ),
        _triangle,
        2.0,
    ),
}


@pytest.mark.parametrize("name", sorted(PERIODIC))
def test_periodic_box_and_tent_match_quadrature(name):
    fn, f, period = PERIODIC[name]
    x, s = _grid(np.linspace(-5, 5, 21), [0.05, 0.2, 0.5, 1.0, 3.0])
    point = lambda c, u: c.const(0.0)  # noqa: E731 - unused above the tiny-width threshold
    box, tent = eval_nodes(
        lambda c, u, sd: [
            K.periodic_box(c, fn, u, c.mul(c.const(SQRT3), sd), point(c, u)),
            K.periodic_tent(c, fn, u, c.mul(c.const(math.sqrt(6)), sd), point(c, u)),
        ],
        u=x,
        sd=s,
    )
    want_box, want_tent = [], []
    for xi, si in zip(x, s, strict=True):
        h, w = SQRT3 * si, math.sqrt(6) * si
        pts = [
            k * period / 2
            for k in range(
                math.floor(2 * (xi - w) / period) - 1, math.ceil(2 * (xi + w) / period) + 2
            )
        ]
        want_box.append(box_quad(f, xi, h, pts))
        val, _ = integrate.quad(
            lambda u, w=w, xi=xi: f(u) * (w - abs(u - xi)) / w**2,
            xi - w,
            xi + w,
            points=[p for p in pts if xi - w < p < xi + w] + [xi],
            limit=400,
            epsabs=1e-13,
        )
        want_tent.append(val)
    _close(box, want_box)
    _close(tent, want_tent)


def test_tent_fract_value():
    (tent,) = eval_nodes(
        lambda c, u, sd: [
            K.periodic_tent(c, K.FRACT, u, c.mul(c.const(math.sqrt(6)), sd), c.const(0.0))
        ],
        u=[2.3],
        sd=[0.2],
    )
    assert tent[0] == pytest.approx(0.3751276, abs=1e-7)


# --- T6: compact kernels near undefined points ---------------------------------------------------
SINGULAR = {
    "sqrt": lambda c, x, h: K.b_power(c, x, K.truncated_h(c, h, c.f(K.Op.ABS, x)), 0.5),
    "x^0.5": lambda c, x, h: K.b_power(c, x, K.truncated_h(c, h, c.f(K.Op.ABS, x)), 0.5),
    "x^-1": lambda c, x, h: K.b_power(c, x, K.truncated_h(c, h, c.f(K.Op.ABS, x)), -1.0),
    "x^-2": lambda c, x, h: K.b_power(c, x, K.truncated_h(c, h, c.f(K.Op.ABS, x)), -2.0),
    "log": lambda c, x, h: K.b_log(c, x, K.truncated_h(c, h, c.f(K.Op.ABS, x))),
    "tan": lambda c, x, h: K.b_tan(c, x, K.truncated_h(c, h, K.tan_distance(c, x))),
}


@pytest.mark.parametrize("name", sorted(SINGULAR))
def test_compact_kernels_stay_finite_near_singularities(name):
    x, s = _grid(np.linspace(1e-3, 1.0, 60), np.geomspace(0.01, 10.0, 25))
    if name == "tan":
        x = x + math.pi / 2 - 1.0  # up to the pole at π/2
    mean, var = eval_nodes(SINGULAR[name], x=x, h=SQRT3 * s)
    assert np.isfinite(mean).all() and np.isfinite(var).all()


def test_effective_half_width_is_at_most_half_the_distance():
    x, s = _grid(np.linspace(1e-3, 1.0, 30), np.geomspace(0.01, 10.0, 12))
    (h,) = eval_nodes(lambda c, x, h: K.truncated_h(c, h, c.f(K.Op.ABS, x)), x=x, h=SQRT3 * s)
    assert np.all(h <= 0.5 * x + 1e-15) and np.all(x - h > 0)


# --- T7: fract truncation ------------------------------------------------------------------------
def test_fract_truncation_keeps_the_dominant_side():
    mean, _ = eval_nodes(lambda c, x, h: K.b_fract(c, x, h), x=[0.01], h=[SQRT3 * 0.02])
    assert abs(mean[0] - 0.5) > 0.3
    (untrunc, _) = eval_nodes(
        lambda c, x, h: K.b_fract(c, x, h, truncate=False), x=[0.01], h=[SQRT3 * 0.02]
    )
    assert abs(untrunc[0] - 0.5) < 0.2  # the bimodal mean the truncation avoids


def test_wide_supports_are_not_truncated():
    x, s = _grid(np.linspace(-3, 3, 25), [0.145, 0.2, 0.5, 1.0])  # width 2√3σ >= T2 = 1/2
    a = eval_nodes(lambda c, x, h: K.b_fract(c, x, h), x=x, h=SQRT3 * s)
    b = eval_nodes(lambda c, x, h: K.b_fract(c, x, h, truncate=False), x=x, h=SQRT3 * s)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])


@pytest.mark.parametrize("x", [0.05, 0.93, 2.5 + 0.11])
def test_fract_truncation_is_continuous_in_sigma(x):
    s = np.arange(0.03, 0.17, 1e-5)  # across the T1..T2 band of box widths
    mean, _ = eval_nodes(lambda c, u, h: K.b_fract(c, u, h), u=np.full_like(s, x), h=SQRT3 * s)
    assert np.abs(np.diff(mean)).max() < 1e-3
