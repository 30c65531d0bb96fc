"""The gradient-error metric of dissertation §2.9: how much a gradient violates the gradient
theorem on a prefiltered version of the program.

For a short segment theta_0 -> theta_1 in parameter space (normalised units theta / range),

    RHS_p = E[f_p(theta_1 + eta; delta)] - E[f_p(theta_0 + eta; delta)]
    LHS_p = sum_j <grad_k f_p(theta(t_j) + eta_j; delta_j), theta_1 - theta_0> / N
    error_p = |RHS_p - LHS_p|,  reported as its mean over pixels

with f_p the sum of a pixel's channels, delta ~ U[-1, 1]^m a sub-pixel offset, eta ~
U[-xi, xi]^n, xi = |theta_1 - theta_0| / (20 sqrt n) (Psi* = U[-1,1]^m x U[-xi,xi]^n). Each
method k samples only the part of Psi* it does not already contain: Aδ prefilters along the
axis it chose at each pixel, so its offsets run along the other axes; AD, FD and SPSA get the
whole box. RHS uses common random numbers for both ends; its noise floor is estimated from two
independent halves. Defaults are the paper's: 10^5 RHS samples, 10^4 quadrature points, one
kernel sample each.

Everything runs as batched JAX evaluations (`jax.vmap` over offsets and parameter vectors of
the lowered program and gradient graphs). Graphs and lowered functions come from the compile
path (`dirax.compile`: the grid-offset pass, then the transform, then the per-sample fields),
which keeps them per program.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import jax
import jax.numpy as jnp
import numpy as np
from tqdm.auto import tqdm

from dirax.analysis import dirac_params
from dirax.compile import ALL_FIELDS, CompileOptions, compile_graph, lower
from dirax.dsl.params import resolve
from dirax.errors import GradientError, check_seed
from dirax.transforms.adelta import AdeltaOptions
from dirax.transforms.offset import OFFSET_PARAM

PAPER_RHS_SAMPLES = 10**5
PAPER_LHS_SAMPLES = 10**4
STEPS = (1e-1, 1e-2, 1e-3, 1e-4, 1e-5)
METRIC_METHODS = ("adelta", "ad", "jax", "fd", "spsa")


@dataclass
class GradientErrorResult:
    """One method's error: the per-pixel map, its mean, and what it was measured against."""

    method: str
    mean: float
    error_map: np.ndarray
    lhs: np.ndarray
    rhs: np.ndarray
    noise_floor: float
    step: float | None = None  # FD / SPSA: the best step (normalised units)
    per_step: dict[float, float] = field(default_factory=dict)


class Segment:
    """The parameter segment, the kernels, and batched JAX renders of one program."""

    def __init__(self, program, params, shape, half_length, direction, seed, batch):
        if not half_length > 0:
            raise GradientError(f"the segment half-length must be > 0, got {half_length!r}")
        self.program, self.shape, self.batch = program, tuple(shape), batch
        values = resolve(program.params, params, program.name)
        self.specs = program.params
        self.center = np.concatenate([values[s.name] for s in self.specs])
        spans = [
            (h - lo) if math.isfinite(h - lo) and h > lo else 1.0
            for s in self.specs
            for lo, h in zip(s.lo, s.hi, strict=True)
        ]
        self.range = np.asarray(spans)
        n = self.center.size
        if n == 0:
            raise GradientError(f"program {program.name!r} has no parameters to measure")
        rng = np.random.default_rng(seed)
        d = rng.normal(size=n) if direction is None else np.asarray(direction, float).reshape(-1)
        if d.size != n or not np.linalg.norm(d) > 0:
            raise GradientError(f"the direction must be a nonzero vector of {n} components")
        self.direction = d / np.linalg.norm(d)
        self.theta0 = self.center - half_length * self.range * self.direction
        self.theta1 = self.center + half_length * self.range * self.direction
        self.delta_theta = self.theta1 - self.theta0
        self.xi = 2 * half_length / (20 * math.sqrt(n))  # normalised units
        self.m = len(program.axes)
        # the program over a grid shifted by the OFFSET_PARAM vector
        self.options = CompileOptions(offsets=True, shape=self.shape)
        self.graph = compile_graph(program, options=self.options)
        self._forward = lower(program, self.options)
        self.channels = max(program.output_size, 1)
        self._render = jax.jit(jax.vmap(self._render_one))

    # --- parameter plumbing -----------------------------------------------------------------
    def _params(self, flat, offset):
        out, k = {}, 0
        for spec in self.specs:
            out[spec.name] = flat[k : k + spec.size]
            k += spec.size
        out[OFFSET_PARAM] = offset
        return out

    def _render_one(self, flat, offset):
        fields, _ = self._forward(self._params(flat, offset), {}, 0)
        return sum(fields)

    def render(self, flats: np.ndarray, offsets: np.ndarray) -> np.ndarray:
        """f_p (sum of channels) for a batch of parameter vectors and grid offsets."""
        out = self._render(jnp.asarray(flats, jnp.float32), jnp.asarray(offsets, jnp.float32))
        return np.asarray(out, dtype=np.float64)

    def draw(self, rng, count: int, axes: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
        """`count` kernel samples: offsets U[-1,1] on `axes` (0 elsewhere), eta in theta units."""
        offsets = np.zeros((count, self.m))
        for a in axes:
            offsets[:, a] = rng.uniform(-1.0, 1.0, size=count)
        eta = rng.uniform(-self.xi, self.xi, size=(count, self.center.size)) * self.range
        return offsets, eta

    def path(self, count: int) -> np.ndarray:
        t = (np.arange(count) + 0.5) / count  # midpoint rule
        return self.theta0[None, :] + t[:, None] * self.delta_theta[None, :]

    def chunks(self, count: int, label: str, progress: bool):
        starts = range(0, count, self.batch)
        if progress:
            starts = tqdm(starts, desc=label, unit="batch", leave=False)
        for s in starts:
            yield s, min(self.batch, count - s)


def estimate_rhs(seg: Segment, samples: int, seed: int, progress: bool):
    """(RHS map, noise floor): two independent halves, common random numbers within each."""
    rng = np.random.default_rng([seed, 1])
    halves = []
    for half in range(2):
        total = np.zeros(tuple(reversed(seg.shape)))
        count = max(samples // 2, 1)
        for _, k in seg.chunks(count, f"RHS {half + 1}/2", progress):
            offsets, eta = seg.draw(rng, k, tuple(range(seg.m)))
            ends = seg.render(seg.theta1 + eta, offsets) - seg.render(seg.theta0 + eta, offsets)
            total += ends.sum(axis=0)
        halves.append(total / count)
    rhs = (halves[0] + halves[1]) / 2
    return rhs, float(np.mean(np.abs(halves[0] - halves[1]))) / 2


class _GradientFields:
    """Batched per-pixel gradient densities of a gradient graph (all channels' cotangent = 1):
    the program compiled under `options` (the segment's offset pass, a transform, fields)."""

    def __init__(self, seg: Segment, options: CompileOptions, densities: bool = True):
        n = seg.center.size if densities else 0
        self.seg, self.n = seg, n
        self.graph = compile_graph(seg.program, options=options)
        fn = lower(seg.program, options)
        ones = {
            name: jnp.ones(tuple(reversed(seg.shape)), jnp.float32) for name in self.graph.inputs
        }

        def one(flat, offset):
            fields, _ = fn(seg._params(flat, offset), ones, 0)
            return fields[:n], fields[-1]  # param densities, last output

        self._fn = jax.jit(jax.vmap(one))

    def __call__(self, flats, offsets):
        dens, last = self._fn(jnp.asarray(flats, jnp.float32), jnp.asarray(offsets, jnp.float32))
        return np.asarray(dens, dtype=np.float64), np.asarray(last)


def _transform_fields(seg: Segment, transform: str, adelta=None, last_only=False):
    """Batched fields of a gradient graph; `last_only` keeps just its last output (so XLA
    compiles none of the parameter densities when only, say, the axis choice is wanted)."""
    options = replace(
        seg.options,
        transform=transform,
        adelta=AdeltaOptions() if adelta is None else adelta,
        fields=(-1,) if last_only else ALL_FIELDS,
    )
    return _GradientFields(seg, options, densities=not last_only)


def lhs_ad(seg: Segment, samples: int, seed: int, progress: bool) -> np.ndarray:
    grads = _transform_fields(seg, "ad")
    rng = np.random.default_rng([seed, 2])
    path = seg.path(samples)
    total = np.zeros(tuple(reversed(seg.shape)))
    for s, k in seg.chunks(samples, "LHS ad", progress):
        offsets, eta = seg.draw(rng, k, tuple(range(seg.m)))
        dens, _ = grads(path[s : s + k] + eta, offsets)
        total += np.tensordot(dens, seg.delta_theta, axes=([1], [0])).sum(axis=0)
    return total / samples


def lhs_adelta(seg: Segment, samples: int, seed: int, progress: bool) -> np.ndarray:
    """Aδ: axis chosen per pixel at zero offset; offsets along the other axes only. Without
    Dirac parameters Aδ is plain AD and has no prefilter of its own, so it is measured as AD."""
    if not dirac_params(compile_graph(seg.program)):
        return lhs_ad(seg, samples, seed, progress)
    m = seg.m
    choose = _transform_fields(seg, "adelta", AdeltaOptions(emit_axis_choice=True), last_only=True)
    per_axis = [_transform_fields(seg, "adelta", AdeltaOptions(axes=(a,))) for a in range(m)]
    rng = np.random.default_rng([seed, 3])
    path = seg.path(samples)
    total = np.zeros(tuple(reversed(seg.shape)))
    for s, k in seg.chunks(samples, "LHS adelta", progress):
        _, eta = seg.draw(rng, k, ())
        flats = path[s : s + k] + eta
        _, choice = choose(flats, np.zeros((k, m)))
        pick = np.zeros((k, *reversed(seg.shape)))
        for a in range(m):
            offsets, _ = seg.draw(rng, k, tuple(b for b in range(m) if b != a))
            dens, _ = per_axis[a](flats, offsets)
            along = np.tensordot(dens, seg.delta_theta, axes=([1], [0]))
            pick += np.where(np.round(choice) == a, along, 0.0)
        total += pick.sum(axis=0)
    return total / samples


def lhs_jax(seg: Segment, samples: int, seed: int, progress: bool) -> np.ndarray:
    """JAX's own autodiff of the lowered program (jumps through jnp.where get no gradient):
    the per-pixel directional derivative along theta_1 - theta_0 by forward mode."""
    rng = np.random.default_rng([seed, 6])
    path = seg.path(samples)
    direction = jnp.asarray(seg.delta_theta, jnp.float32)

    def one(flat, offset):
        return jax.jvp(lambda f: seg._render_one(f, offset), (flat,), (direction,))[1]

    along = jax.jit(jax.vmap(one))
    total = np.zeros(tuple(reversed(seg.shape)))
    for s, k in seg.chunks(samples, "LHS jax", progress):
        offsets, eta = seg.draw(rng, k, tuple(range(seg.m)))
        flats = jnp.asarray(path[s : s + k] + eta, jnp.float32)
        total += np.asarray(along(flats, jnp.asarray(offsets, jnp.float32)), np.float64).sum(0)
    return total / samples


def lhs_fd(seg: Segment, samples: int, seed: int, progress: bool, step: float) -> np.ndarray:
    """Central differences per parameter (normalised step), dotted with theta_1 - theta_0."""
    rng = np.random.default_rng([seed, 4])
    path = seg.path(samples)
    n = seg.center.size
    total = np.zeros(tuple(reversed(seg.shape)))
    moves = np.eye(n) * (step * seg.range)[None, :]
    for s, k in seg.chunks(samples, f"LHS fd h={step:g}", progress):
        offsets, eta = seg.draw(rng, k, tuple(range(seg.m)))
        base = path[s : s + k] + eta
        for i in range(n):
            plus = seg.render(base + moves[i], offsets)
            minus = seg.render(base - moves[i], offsets)
            slope = (plus - minus) / (2 * step * seg.range[i])
            total += seg.delta_theta[i] * slope.sum(axis=0)
    return total / samples


def lhs_spsa(seg, samples: int, seed: int, progress: bool, step: float, draws: int) -> np.ndarray:
    """SPSA with `draws` Rademacher directions per quadrature point."""
    rng = np.random.default_rng([seed, 5])
    path = seg.path(samples)
    total = np.zeros(tuple(reversed(seg.shape)))
    for s, k in seg.chunks(samples, f"LHS spsa h={step:g}", progress):
        offsets, eta = seg.draw(rng, k, tuple(range(seg.m)))
        base = path[s : s + k] + eta
        for _ in range(draws):
            signs = rng.choice([-1.0, 1.0], size=base.shape)
            move = step * seg.range[None, :] * signs
            slope = (seg.render(base + move, offsets) - seg.render(base - move, offsets)) / (
                2 * step
            )
            along = (signs / seg.range[None, :]) @ seg.delta_theta  # <D / range, dtheta>
            total += np.tensordot(along, slope, axes=([0], [0])) / draws
    return total / samples


def gradient_errors(
    program,
    params=None,
    methods=METRIC_METHODS,
    *,
    width=None,
    height=None,
    shape=None,
    half_length=2e-3,
    direction=None,
    rhs_samples=PAPER_RHS_SAMPLES,
    lhs_samples=PAPER_LHS_SAMPLES,
    steps=STEPS,
    spsa_draws=2,
    seed=0,
    batch=64,
    progress=False,
) -> dict[str, GradientErrorResult]:
    """The §2.9 error of several gradient methods on one segment, sharing one RHS estimate."""
    unknown = [m for m in methods if m not in METRIC_METHODS]
    if unknown:
        raise GradientError(f"unknown methods {unknown}; the metric knows {METRIC_METHODS}")
    for name, value in (("rhs_samples", rhs_samples), ("lhs_samples", lhs_samples)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 2:
            raise GradientError(f"{name} must be an integer >= 2, got {value!r}")
    if any(not (isinstance(h, int | float) and h > 0) for h in steps):
        raise GradientError(f"every step must be a positive number, got {steps!r}")
    seed = check_seed(seed)
    dims = program.grid_dims(width, height, shape)
    seg = Segment(program, params, dims, half_length, direction, seed, batch)
    rhs, noise = estimate_rhs(seg, rhs_samples, seed, progress)

    def result(method, lhs, step=None, per_step=None):
        error = np.abs(rhs - lhs)
        return GradientErrorResult(
            method, float(error.mean()), error, lhs, rhs, noise, step, per_step or {}
        )

    out = {}
    for method in methods:
        if method == "adelta":
            out[method] = result(method, lhs_adelta(seg, lhs_samples, seed, progress))
        elif method == "ad":
            out[method] = result(method, lhs_ad(seg, lhs_samples, seed, progress))
        elif method == "jax":
            out[method] = result(method, lhs_jax(seg, lhs_samples, seed, progress))
        else:
            tried = {}
            for h in steps:
                if method == "fd":
                    lhs = lhs_fd(seg, lhs_samples, seed, progress, h)
                else:
                    lhs = lhs_spsa(seg, lhs_samples, seed, progress, h, spsa_draws)
                tried[h] = result(method, lhs, h)
            best = min(tried.values(), key=lambda r: r.mean)
            best.per_step = {h: r.mean for h, r in tried.items()}
            out[method] = best
    return out


def gradient_error(program, params=None, method="adelta", **options) -> GradientErrorResult:
    """The §2.9 error of one method (see `gradient_errors` for the options)."""
    return gradient_errors(program, params, (method,), **options)[method]
