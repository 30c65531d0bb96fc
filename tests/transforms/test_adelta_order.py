"""First-order correctness (Theorems 1-2; spec ch2-3 §5.4 and §13 T8): on an e_c program the
Aδ gradient's error against the exactly prefiltered derivative shrinks linearly with the
kernel size, while plain AD does not converge at all near the jump."""

from __future__ import annotations

import numpy as np

import dirax as dx

THETA = 0.1
NODES, WEIGHTS = np.polynomial.legendre.leggauss(40)


def f(x, theta):
    return np.exp(theta * x) * (np.sin(x) + theta - 0.3 >= 0) + x * theta


def prefiltered(x0, eps, theta):
    """(1 / 2 eps) * integral of f over [x0 - eps, x0 + eps], split at the jump."""
    root = np.arcsin(0.3 - theta)
    edges = sorted({x0 - eps, x0 + eps, *([root] if abs(root - x0) < eps else [])})
    total = 0.0
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        xs = (b - a) / 2 * NODES + (a + b) / 2
        total += (b - a) / 2 * np.sum(WEIGHTS * f(xs, theta))
    return total / (2 * eps)


def reference(x0, eps, h=1e-6):
    return (prefiltered(x0, eps, THETA + h) - prefiltered(x0, eps, THETA - h)) / (2 * h)


def ours(x0, eps, method="adelta"):
    @dx.program(params={"t": dx.param(THETA)}, axes=("x",))
    def ec(x, p):
        u = x0 + (x - 1.5) * eps  # sample 1 sits at u = x0, its neighbours at x0 -/+ eps
        return dx.exp(p.t * u) * dx.select(dx.sin(u) + p.t - 0.3 >= 0.0, 1.0, 0.0) + u * p.t

    cot = np.array([0.0, 1.0, 0.0])
    grads = ec.vjp({}, cot, method=method, backend="numpy", dtype="float64")
    return float(grads["t"])


def test_relative_error_near_the_jump_shrinks_linearly():
    root = np.arcsin(0.3 - THETA)
    epsilons = 0.2 * 2.0 ** -np.arange(6)
    worst = []
    for eps in epsilons:
        errors = []
        for s in (0.1, 0.3, 0.5, 0.7, 0.9):  # where the jump sits inside the right half kernel
            x0 = root - s * eps
            errors.append(abs(ours(x0, eps) / reference(x0, eps) - 1))
        worst.append(max(errors))
    slope = np.polyfit(np.log(epsilons), np.log(worst), 1)[0]
    assert slope >= 0.9, (slope, worst)
    assert worst[-1] <= 1e-3, worst
    # plain AD misses the Dirac term entirely: its ratio does not approach 1
    x0 = root - 0.5 * epsilons[2]
    assert abs(ours(x0, epsilons[2], "ad") / reference(x0, epsilons[2]) - 1) > 0.5


def test_absolute_error_away_from_the_jump_shrinks_linearly():
    epsilons = 0.2 * 2.0 ** -np.arange(6)
    errors = [abs(ours(1.0, eps) - reference(1.0, eps)) for eps in epsilons]
    slope = np.polyfit(np.log(epsilons), np.log(errors), 1)[0]
    assert 0.9 <= slope <= 2.1, (slope, errors)
