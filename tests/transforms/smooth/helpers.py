"""Shared helpers of the smoothing tests: evaluate a kernel or a program on the NumPy reference
(float64), and reference integrals (Gauss-Hermite for the Gaussian kernel, adaptive quadrature
for the box kernel)."""

from __future__ import annotations

import math
import warnings

import numpy as np
from scipy import integrate

from dirax.backends import numpy_ref
from dirax.ir import Graph, GraphBuilder, Op
from dirax.transforms.smooth.context import SmoothContext
from dirax.transforms.smooth.kernels import Moments

GH_NODES, GH_WEIGHTS = np.polynomial.hermite_e.hermegauss(160)


def context() -> tuple[GraphBuilder, SmoothContext]:
    b = GraphBuilder()
    dummy = Graph("kernel", (b.const(0.0),), ("i",), ())
    return b, SmoothContext(b, dummy, (1.0,), {})


def eval_nodes(build, **fields):
    """Evaluate `build(ctx, *input nodes)` (nodes, Moments or a list of them) on 1D fields."""
    b, ctx = context()
    names = tuple(fields)
    leaves = [b.leaf(Op.INPUT, n) for n in names]
    out = build(ctx, *leaves)
    if isinstance(out, Moments):
        out = [out.mean, out.var]
    out = list(out) if isinstance(out, list | tuple) else [out]
    out = [ctx.as_float(o) if o.dtype.value == "bool" else o for o in out]
    arrays = {k: np.asarray(v, dtype=np.float64).ravel() for k, v in fields.items()}
    n = len(next(iter(arrays.values())))
    graph = Graph("kernel", tuple(out), ("i",), (), inputs=names)
    with warnings.catch_warnings():  # NaN outside a function's domain is expected here
        warnings.simplefilter("ignore", numpy_ref.NonFiniteWarning)
        res = numpy_ref.evaluate(graph, (n,), {}, inputs=arrays, dtype=np.float64)
    return [np.asarray(f) for f in res.fields]


def gauss_expect(f, mu, sigma):
    """E[f(X)], X ~ N(mu, sigma^2), by 160-point Gauss-Hermite (for smooth f)."""
    return float(np.sum(GH_WEIGHTS * f(mu + sigma * GH_NODES)) / math.sqrt(2 * math.pi))


def gauss_quad(f, mu, sigma, points=None):
    """E[f(X)] by adaptive quadrature against the Gaussian density (for kinks and jumps)."""
    lo, hi = mu - 12 * sigma, mu + 12 * sigma
    pts = [p for p in (points or []) if lo < p < hi]
    dens = lambda u: f(u) * math.exp(-0.5 * ((u - mu) / sigma) ** 2)  # noqa: E731
    val, _ = integrate.quad(dens, lo, hi, points=pts or None, limit=400, epsabs=1e-13, epsrel=1e-12)
    return val / (sigma * math.sqrt(2 * math.pi))


def box_quad(f, x, h, points=None):
    """The mean of f over [x - h, x + h] by adaptive quadrature."""
    pts = [p for p in (points or []) if x - h < p < x + h]
    val, _ = integrate.quad(
        f, x - h, x + h, points=pts or None, limit=400, epsabs=1e-13, epsrel=1e-12
    )
    return val / (2 * h)
