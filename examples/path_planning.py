"""Path planning around obstacles: the toy of dissertation §2.6 (spec §7), with dirax.

A point starts at rest at (-9, -5) and must reach (9, 5). Its trajectory has 10 segments of
constant acceleration, each (a_x, a_y, dt): 30 parameters; velocity is piecewise linear and
position piecewise quadratic. Obstacles are where the Griewank-like function

    G(x, y) = (x^2 + y^2) / 4000 - cos(x) cos(y / sqrt 2) + 1

exceeds 1.2 (the scene is [-10, 10]^2; G is used as is everywhere, also outside it); the
obstacle field is 1e4 inside and 0 outside. The objective is

    L = L_dist + L_fuel + L_repulsion          (+ a soft barrier on dt, not reported)
    L_dist      = 1e3 |p_end - target|^2
    L_fuel      = sum over segments of |a| |dt|
    L_repulsion = field integrated along the path (arc length: field * speed * |dt|),
                  by midpoint quadrature with 10 samples per segment
    barrier     = 1e2 * sum (max(0, 0.01 - dt) / 0.01)^2   (0 for dt >= 0.01, 1e2 at dt = 0)

(|dt| rather than dt: with a negative duration the plain product would reward going backwards
in time through an obstacle; the barrier keeps dt > 0 anyway.)

How the parts are differentiated:

- L_repulsion is the only discontinuous part. It is a 1D dirax program over the sampling axis
  "t" = quadrature sample index (100 samples; sample i lies in segment i // 10 at local
  fraction ((i % 10) + 0.5) / 10). The program computes the sample's position in closed form
  (Python loops over the segments, `dx.select` on the parameter-free segment index) and returns
  field(pos) * speed * |dt_k| / 10. `dx.jax_function(..., method="adelta")` gives Aδ's
  gradient, whose H rule acts between consecutive quadrature samples; method="ad" gives plain
  AD of the same program, which is zero through the obstacle edges.
- L_dist, L_fuel and the barrier are continuous: they are written directly in JAX and
  differentiated by `jax.grad` (identical for every method).
- "fd" ignores both and takes central differences of the whole loss (barrier included; the
  same jitted float32 forward), 2 * 30 loss evaluations per step, for the 5 step sizes
  1e-1 ... 1e-5; FD* is the step with the lowest final objective. The 60 evaluations run as 60
  jitted calls ("loop", the default) or as one vmapped call ("batched"); both are timed.

Everything is optimised with Adam (optax), lr 0.01, from the straight line (dt = 1, equal
accelerations 2 (target - start) / 10^2). The final paths are checked for collisions with 1000
samples per segment, and the run writes a plot of the field and the paths.

Run:  .venv/bin/python examples/path_planning.py [--iters 6000] [--fd-iters N] [--out PNG]
"""

from __future__ import annotations

import argparse
import functools
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import optax
from tqdm import tqdm

import dirax as dx

# --- the scene (spec §7, CODE-HINT) ------------------------------------------------------------

N_SEGMENTS = 10
SAMPLES_PER_SEGMENT = 10  # quadrature samples per segment
N_SAMPLES = N_SEGMENTS * SAMPLES_PER_SEGMENT
DENSE_PER_SEGMENT = 1000  # collision check
START = (-9.0, -5.0)
TARGET = (9.0, 5.0)
EXTENT = 10.0  # the scene is [-10, 10]^2
OBSTACLE_LEVEL = 1.2
FIELD_VALUE = 1e4
W_DIST = 1e3
W_FUEL = 1.0
W_BARRIER = 1e2
DT_MIN = 1e-2  # the barrier acts below this duration
SPEED_EPS = 1e-12  # keeps d|v| finite at v = 0

LR = 0.01
DEFAULT_ITERS = 6000
FD_STEPS = (1e-1, 1e-2, 1e-3, 1e-4, 1e-5)
METHODS = ("adelta", "ad", "fd")


def griewank(x, y, cos=np.cos):
    """G(x, y) for numbers, arrays (np/jnp: pass their cos) or traced dirax values (dx.cos)."""
    return (x * x + y * y) / 4000.0 - cos(x) * cos(y / math.sqrt(2.0)) + 1.0


def obstacle_field(x, y):
    """The field on arrays: FIELD_VALUE inside the obstacles (G > 1.2), 0 outside."""
    return np.where(griewank(x, y) > OBSTACLE_LEVEL, FIELD_VALUE, 0.0)


def initial_params() -> dict[str, np.ndarray]:
    """The straight line: dt = 1 and the equal accelerations 2 (target - start) / 10^2.

    With zero initial velocity, constant acceleration a over total time T = 10 covers a T^2 / 2,
    so this reaches the target exactly along the straight segment.
    """
    a = [2.0 * (t - s) / N_SEGMENTS**2 for s, t in zip(START, TARGET, strict=True)]
    return {
        "ax": np.full(N_SEGMENTS, a[0]),
        "ay": np.full(N_SEGMENTS, a[1]),
        "dt": np.ones(N_SEGMENTS),
    }


def segment_states(ax, ay, dt):
    """(x, y, vx, vy) at the start of every segment and at the end: N_SEGMENTS + 1 tuples.

    Plain arithmetic on indexable sequences, so it runs on floats, NumPy/JAX arrays and traced
    dirax parameters alike.
    """
    x, y, vx, vy = START[0], START[1], 0.0, 0.0
    states = []
    for k in range(N_SEGMENTS):
        states.append((x, y, vx, vy))
        x = x + vx * dt[k] + 0.5 * ax[k] * dt[k] * dt[k]
        y = y + vy * dt[k] + 0.5 * ay[k] * dt[k] * dt[k]
        vx = vx + ax[k] * dt[k]
        vy = vy + ay[k] * dt[k]
    states.append((x, y, vx, vy))
    return states


# --- the discontinuous part: a 1D dirax program over quadrature samples ------------------------


def build_repulsion_program() -> dx.Program:
    """field(pos(t)) * speed(t) * |dt_k| / 10 at quadrature sample t (coordinate i + 0.5).

    Summing the output over the 100 samples gives L_repulsion (midpoint rule in each segment).
    The segment index only depends on t, never on a parameter, so its selects put no jump that
    moves with the parameters (Aδ adds no Dirac term for them); the only Dirac discontinuity is
    the obstacle boundary. The static analysis still counts the position as discontinuous
    (it comes out of selects), so Aδ differentiates G(pos) with secants between neighbouring
    samples rather than with AD; both are first-order accurate here.
    """
    init = initial_params()
    params = {name: dx.param(tuple(float(v) for v in init[name])) for name in ("ax", "ay", "dt")}

    @dx.program(params=params, axes=("t",), name="path_repulsion")
    def path_repulsion(t, p):
        states = segment_states(p.ax, p.ay, p.dt)
        x = y = vx = vy = w = None
        for k in reversed(range(N_SEGMENTS)):  # nested selects: segment k for t < 10 (k + 1)
            x0, y0, vx0, vy0 = states[k]
            tau = (t - k * SAMPLES_PER_SEGMENT) / SAMPLES_PER_SEGMENT * p.dt[k]  # time in seg.
            seg = (
                x0 + vx0 * tau + 0.5 * p.ax[k] * tau * tau,
                y0 + vy0 * tau + 0.5 * p.ay[k] * tau * tau,
                vx0 + p.ax[k] * tau,
                vy0 + p.ay[k] * tau,
                dx.abs(p.dt[k]) / SAMPLES_PER_SEGMENT,  # quadrature weight (arc length >= 0)
            )
            if x is None:  # the last segment also covers everything past the end
                x, y, vx, vy, w = seg
            else:
                here = t < (k + 1) * SAMPLES_PER_SEGMENT
                x, y, vx, vy, w = (
                    dx.select(here, new, old)
                    for new, old in zip(seg, (x, y, vx, vy, w), strict=True)
                )
        speed = dx.sqrt(vx * vx + vy * vy + SPEED_EPS)
        inside = griewank(x, y, dx.cos) > OBSTACLE_LEVEL
        return dx.select(inside, FIELD_VALUE, 0.0) * speed * w

    return path_repulsion


# --- the continuous parts, in JAX --------------------------------------------------------------


def continuous_losses(params):
    """(L_dist, L_fuel, barrier) as JAX scalars, from a dict of (10,) arrays."""
    ax, ay, dt = params["ax"], params["ay"], params["dt"]
    x, y, _, _ = segment_states(ax, ay, dt)[-1]
    dist = W_DIST * ((x - TARGET[0]) ** 2 + (y - TARGET[1]) ** 2)
    fuel = W_FUEL * jnp.sum(jnp.sqrt(ax * ax + ay * ay + SPEED_EPS) * jnp.abs(dt))
    barrier = W_BARRIER * jnp.sum((jnp.maximum(DT_MIN - dt, 0.0) / DT_MIN) ** 2)
    return dist, fuel, barrier


def make_loss(program: dx.Program, method: str):
    """loss(params) -> (total, (dist, fuel, repulsion)); repulsion's VJP is `method`'s."""
    repulsion = dx.jax_function(program, shape=(N_SAMPLES,), method=method)

    def loss(params):
        rep = jnp.sum(repulsion(params))
        dist, fuel, barrier = continuous_losses(params)
        return dist + fuel + rep + barrier, (dist, fuel, rep)

    return loss


def _flatten(params):
    return jnp.concatenate([params["ax"], params["ay"], params["dt"]])


def _unflatten(flat):
    n = N_SEGMENTS
    return {"ax": flat[:n], "ay": flat[n : 2 * n], "dt": flat[2 * n :]}


def make_gradient(program: dx.Program, method: str):
    """grad(params) -> (grads, (total, dist, fuel, repulsion)) for "adelta" or "ad"."""
    if method not in ("adelta", "ad"):
        raise ValueError(f"make_gradient takes 'adelta' or 'ad', got {method!r}")
    value_and_grad = jax.value_and_grad(make_loss(program, method), has_aux=True)

    def grad(params):
        (total, parts), g = value_and_grad(params)
        return g, (total, *parts)

    return grad


def make_fd_gradient(program: dx.Program, fd_step: float, mode: str = "loop"):
    """Central differences of the whole loss (barrier included): 2 * 30 loss evaluations.

    mode "loop": one call of a jitted forward loss per evaluation, one after the other (the
    plain way to write FD, and how the dissertation's notebook counts it). mode "batched":
    all 60 evaluations in one jitted call (`jax.vmap`), which XLA runs as one wide program.
    """
    if not (fd_step > 0 and math.isfinite(fd_step)):
        raise ValueError(f"the FD step must be a positive number, got {fd_step!r}")
    loss = make_loss(program, "ad")  # forward only: its VJP is never used
    n = 3 * N_SEGMENTS
    moves = fd_step * np.concatenate([np.eye(n), -np.eye(n)]).astype(np.float32)

    def total_of(flat):
        return loss(_unflatten(flat))[0]

    def slopes(values):
        return _unflatten((values[:n] - values[n:]) / (2.0 * fd_step))

    if mode == "batched":

        @jax.jit
        def grad(params):
            flat = _flatten(params)
            return slopes(jax.vmap(total_of)(flat[None, :] + moves)), jnp.stack(loss(params)[1])

        return grad
    if mode != "loop":
        raise ValueError(f"FD mode is 'loop' or 'batched', got {mode!r}")
    forward = jax.jit(lambda params, move: total_of(_flatten(params) + move))
    parts_of = jax.jit(lambda params: jnp.stack(loss(params)[1]))
    finish = jax.jit(lambda values: slopes(jnp.stack(values)))
    shifted = [jnp.asarray(m) for m in moves]

    def grad(params):
        values = [forward(params, m) for m in shifted]  # 60 calls, one evaluation each
        return finish(values), parts_of(params)

    return grad


# --- optimisation ------------------------------------------------------------------------------


@dataclass
class Result:
    """One optimisation run: final parameters, losses along the way and the time it took."""

    method: str
    params: dict[str, np.ndarray]
    iters: int
    seconds_per_iter: float
    history: np.ndarray  # (iters, 3): dist, fuel, repulsion (quadrature) before each step
    fd_step: float | None = None
    fd_mode: str | None = None
    report: dict = field(default_factory=dict)  # filled by evaluate()

    @property
    def label(self) -> str:
        return f"fd(h={self.fd_step:g})" if self.method == "fd" else self.method


_STEPS: dict = {}  # (id(program), method, fd_step, fd_mode, lr) -> (program, optimizer, step)


@functools.lru_cache(maxsize=1)
def default_program() -> dx.Program:
    """The repulsion program, built once (so repeated runs reuse the compiled steps)."""
    return build_repulsion_program()


def make_step(program: dx.Program, method: str, fd_step=None, fd_mode="loop", lr=LR):
    """(optimizer, step): step(params, state) -> (params, state, [dist, fuel, repulsion]).

    One step is one jitted call (gradient + Adam update) for "adelta", "ad" and batched FD, and
    60 jitted forward calls plus a jitted update for FD in "loop" mode. Cached per program and
    settings, so restarts do not compile again.
    """
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {METHODS}")
    if method == "fd" and fd_step is None:
        raise ValueError("method 'fd' needs fd_step")
    key = (id(program), method, fd_step if method == "fd" else None, fd_mode, lr)
    hit = _STEPS.get(key)
    if hit is not None and hit[0] is program:
        return hit[1], hit[2]
    opt = optax.adam(lr)

    @jax.jit
    def update(params, state, g):
        updates, state = opt.update(g, state, params)
        return optax.apply_updates(params, updates), state

    if method == "fd":
        fd_grad = make_fd_gradient(program, fd_step, fd_mode)

        def step(params, state):
            g, parts = fd_grad(params)
            return (*update(params, state, g), parts)

    else:
        grad = make_gradient(program, method)

        @jax.jit
        def step(params, state):
            g, values = grad(params)
            return (*update(params, state, g), jnp.stack(values[1:]))

    _STEPS[key] = (program, opt, step)
    return opt, step


def optimise(
    method: str,
    iters: int = DEFAULT_ITERS,
    *,
    fd_step: float | None = None,
    fd_mode: str = "loop",
    program: dx.Program | None = None,
    init: dict | None = None,
    lr: float = LR,
    progress: bool = True,
) -> Result:
    """Adam (optax, lr 0.01) on the 30 path parameters with `method`'s gradient.

    `init` defaults to the straight line. The time per iteration is the wall time of all
    iterations over `iters`; compilation happens in a warm-up step that is neither timed nor
    applied.
    """
    if iters < 1:
        raise ValueError("iters must be >= 1")
    program = program or default_program()
    opt, step = make_step(program, method, fd_step, fd_mode, lr)
    params = {k: jnp.asarray(v, jnp.float32) for k, v in (init or initial_params()).items()}
    state = opt.init(params)
    jax.block_until_ready(step(params, state))  # compile (once per program and settings)
    history = []
    label = method + (f" h={fd_step:g}" if method == "fd" else "")
    bar = tqdm(total=iters, desc=f"{label:>10}", disable=not progress, leave=False, mininterval=0.5)
    start = time.perf_counter()
    for _ in range(iters):
        params, state, parts = step(params, state)
        history.append(parts)
        bar.update()
    jax.block_until_ready(params)
    elapsed = time.perf_counter() - start
    bar.close()
    final = {k: np.asarray(v, dtype=np.float64) for k, v in params.items()}
    hist = np.stack(jax.device_get(history)).astype(np.float64)
    return Result(method, final, iters, elapsed / iters, hist, fd_step, fd_mode)


# --- evaluation --------------------------------------------------------------------------------


def dense_path(params, per_segment: int = DENSE_PER_SEGMENT):
    """Midpoint samples of the path, float64: (x, y, speed, weight), each (10 * per_segment,)."""
    ax, ay, dt = (np.asarray(params[k], dtype=np.float64) for k in ("ax", "ay", "dt"))
    states = segment_states(ax, ay, dt)
    frac = (np.arange(per_segment) + 0.5) / per_segment
    xs, ys, speeds, weights = [], [], [], []
    for k in range(N_SEGMENTS):
        x0, y0, vx0, vy0 = states[k]
        tau = frac * dt[k]
        xs.append(x0 + vx0 * tau + 0.5 * ax[k] * tau**2)
        ys.append(y0 + vy0 * tau + 0.5 * ay[k] * tau**2)
        speeds.append(np.hypot(vx0 + ax[k] * tau, vy0 + ay[k] * tau))
        weights.append(np.full(per_segment, abs(dt[k]) / per_segment))
    return tuple(np.concatenate(v) for v in (xs, ys, speeds, weights))


def path_points(params, per_segment: int = 50) -> np.ndarray:
    """(M, 2) points along the path from the start to the end, for plotting."""
    x, y, _, _ = dense_path(params, per_segment)
    ax, ay, dt = (np.asarray(params[k], dtype=np.float64) for k in ("ax", "ay", "dt"))
    end = segment_states(ax, ay, dt)[-1]
    return np.concatenate([[START], np.stack([x, y], axis=1), [end[:2]]])


def dense_collision_check(params, per_segment: int = DENSE_PER_SEGMENT) -> dict:
    """L_repulsion with `per_segment` samples per segment, and whether any sample is inside."""
    x, y, speed, weight = dense_path(params, per_segment)
    inside = griewank(x, y) > OBSTACLE_LEVEL
    return {
        "repulsion": float(np.sum(np.where(inside, FIELD_VALUE, 0.0) * speed * weight)),
        "collides": bool(inside.any()),
        "inside_fraction": float(inside.mean()),
    }


def evaluate(params) -> dict:
    """Final losses in float64: L_dist, L_fuel, dense L_repulsion, the objective, collision."""
    ax, ay, dt = (np.asarray(params[k], dtype=np.float64) for k in ("ax", "ay", "dt"))
    x, y, _, _ = segment_states(ax, ay, dt)[-1]
    end_error = math.hypot(x - TARGET[0], y - TARGET[1])
    fuel = W_FUEL * float(np.sum(np.hypot(ax, ay) * np.abs(dt)))
    check = dense_collision_check(params)
    dist = W_DIST * end_error**2
    return {
        "dist": dist,
        "fuel": fuel,
        "repulsion": check["repulsion"],
        "objective": dist + fuel + check["repulsion"],
        "collides": check["collides"],
        "inside_fraction": check["inside_fraction"],
        "end_error": end_error,
        "min_dt": float(dt.min()),
        "total_time": float(dt.sum()),
    }


def quadrature_repulsion(program: dx.Program, params) -> float:
    """L_repulsion with the program's 10 samples per segment (NumPy backend, float64)."""
    out = program.render(shape=(N_SAMPLES,), params=params, backend="numpy", dtype=np.float64)
    return float(np.sum(out))


# --- plot --------------------------------------------------------------------------------------


def plot(results: list[Result], init: dict, path: Path, title: str = "") -> Path:
    """The obstacle field with the straight-line initialisation and the final paths.

    The field is drawn over [-10, 10]^2 and further out if a path leaves that square (G is
    defined everywhere and the collision check uses it everywhere).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = [path_points(init)] + [path_points(r.params) for r in results]
    reach = max(EXTENT, *(float(np.abs(p).max()) for p in paths))
    lim = EXTENT if reach <= EXTENT else math.ceil(reach + 0.5)
    grid = np.linspace(-lim, lim, 801)
    gx, gy = np.meshgrid(grid, grid)
    fig, axes = plt.subplots(figsize=(7.5, 6.8))
    axes.imshow(
        obstacle_field(gx, gy) > 0,
        extent=(-lim, lim, -lim, lim),
        origin="lower",
        cmap="Greys",
        vmin=0,
        vmax=1.6,
        interpolation="nearest",
    )
    if lim > EXTENT:
        box = [-EXTENT, EXTENT, EXTENT, -EXTENT, -EXTENT]
        axes.plot(box, box[1:] + box[:1], color="0.5", lw=0.8, ls=":")
    colors = {"adelta": "tab:red", "ad": "tab:blue", "fd": "tab:green"}
    axes.plot(*paths[0].T, color="0.2", ls="--", lw=1.2, label="init (straight line)")
    for r, p in zip(results, paths[1:], strict=True):
        color = colors.get(r.method, "tab:purple")
        name = {"adelta": "Aδ (ours)", "ad": "AD"}.get(r.method) or f"FD* (h={r.fd_step:g})"
        e = r.report or evaluate(r.params)
        tag = "collides" if e.get("collides") else "collision-free"
        label = f"{name}: {tag}, |end - target| {e['end_error']:.2g}, L_fuel {e['fuel']:.2f}"
        axes.plot(*p.T, color=color, lw=2.0, label=label)
        joints = np.asarray(segment_states(r.params["ax"], r.params["ay"], r.params["dt"]))
        axes.plot(joints[1:-1, 0], joints[1:-1, 1], "o", color=color, ms=3)
    axes.plot(*START, "ks", ms=7)
    axes.plot(*TARGET, "k*", ms=12)
    axes.set_xlim(-lim, lim)
    axes.set_ylim(-lim, lim)
    axes.set_aspect("equal")
    axes.set_title(title or "path planning (diss. §2.6): obstacles where G(x, y) > 1.2")
    axes.legend(loc="lower right", fontsize=8, framealpha=0.9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


# --- command line ------------------------------------------------------------------------------

HEADER = (
    f"{'method':<14} {'L_dist':>10} {'L_fuel':>8} {'L_rep dense':>11} {'objective':>10} "
    f"{'|end-tgt|':>9} {'collides':>8} {'min dt':>7} {'iters':>6} {'ms/iter':>8}"
)


def _row(label: str, r: Result) -> str:
    e = r.report
    return (
        f"{label:<14} {e['dist']:>10.4g} {e['fuel']:>8.3f} {e['repulsion']:>11.4g} "
        f"{e['objective']:>10.4g} {e['end_error']:>9.2e} {'yes' if e['collides'] else 'no':>8} "
        f"{e['min_dt']:>7.3f} {r.iters:>6} {1e3 * r.seconds_per_iter:>8.3f}"
    )


def perturbed_init(noise: float, seed: int) -> dict[str, np.ndarray]:
    """The straight line with every parameter scaled by (1 + noise * N(0, 1))."""
    init = initial_params()
    if noise <= 0:
        return init
    rng = np.random.default_rng(seed)
    return {k: v * (1.0 + noise * rng.standard_normal(v.shape)) for k, v in init.items()}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--iters", type=int, default=DEFAULT_ITERS, help="Adam iterations")
    parser.add_argument(
        "--fd-iters", type=int, default=None, help="iterations per FD step size (default: --iters)"
    )
    parser.add_argument(
        "--fd-steps", type=float, nargs="+", default=list(FD_STEPS), help="FD step sizes"
    )
    parser.add_argument(
        "--fd-mode",
        choices=("loop", "batched"),
        default="loop",
        help="FD's 60 loss evaluations: one jitted call each (loop) or one vmapped call",
    )
    parser.add_argument(
        "--timing-iters",
        type=int,
        default=300,
        help="iterations of the other FD mode, run only to time it (0: skip)",
    )
    parser.add_argument(
        "--init-noise",
        type=float,
        default=0.0,
        help="perturb the straight-line init by this relative Gaussian noise (robustness runs)",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of --init-noise")
    parser.add_argument("--out", type=Path, default=Path("out/path_planning.png"), help="plot")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bars")
    args = parser.parse_args(argv)
    fd_iters = args.fd_iters or args.iters
    progress = not args.no_progress and sys.stderr.isatty()  # no bars in logs

    program = default_program()
    straight = initial_params()
    start_report = evaluate(straight)
    print(
        f"straight-line init: collides={start_report['collides']} "
        f"({100 * start_report['inside_fraction']:.1f}% of its dense samples inside obstacles); "
        f"L_repulsion dense {start_report['repulsion']:.4g}, "
        f"quadrature {quadrature_repulsion(program, straight):.4g}; "
        f"L_fuel {start_report['fuel']:.4f}; L_dist {start_report['dist']:.3g}"
    )
    assert start_report["collides"], "the straight-line initialisation must hit an obstacle"
    init = perturbed_init(args.init_noise, args.seed)
    if args.init_noise > 0:
        print(f"init: straight line perturbed by {args.init_noise:g} (seed {args.seed})")

    def run(method, iters, **kw):
        r = optimise(method, iters, program=program, init=init, progress=progress, **kw)
        r.report = evaluate(r.params)
        return r

    ours, ad = run("adelta", args.iters), run("ad", args.iters)
    fd_runs = [run("fd", fd_iters, fd_step=h, fd_mode=args.fd_mode) for h in args.fd_steps]
    fd_best = min(fd_runs, key=lambda r: r.report["objective"])

    print(f"\n{HEADER}")
    print(_row("Aδ (adelta)", ours))
    print(_row("AD", ad))
    for r in fd_runs:
        print(_row(f"FD h={r.fd_step:g}" + ("*" if r is fd_best else ""), r))
    print(
        "(L_rep dense and collides: 1000 samples per segment; objective = L_dist + L_fuel + "
        "L_rep dense; FD* = lowest objective)"
    )
    fd_mean = float(np.mean([r.seconds_per_iter for r in fd_runs]))
    print(
        f"\ntime per iteration, FD* / Aδ ({args.fd_mode!r} FD): "
        f"{fd_best.seconds_per_iter / ours.seconds_per_iter:.1f}x "
        f"(all FD steps: {fd_mean / ours.seconds_per_iter:.1f}x; "
        f"AD / Aδ: {ad.seconds_per_iter / ours.seconds_per_iter:.2f}x; "
        f"paper: FD 17x, authors' notebook 16.6x)"
    )
    if args.timing_iters > 0:
        other = "batched" if args.fd_mode == "loop" else "loop"
        timed = optimise(
            "fd",
            args.timing_iters,
            fd_step=fd_best.fd_step,
            fd_mode=other,
            program=program,
            init=init,
            progress=progress,
        )
        print(
            f"FD in {other!r} mode ({args.timing_iters} iterations, timing only): "
            f"{1e3 * timed.seconds_per_iter:.3f} ms/iter = "
            f"{timed.seconds_per_iter / ours.seconds_per_iter:.1f}x Aδ"
        )
    print(
        f"FD* (h={fd_best.fd_step:g}) L_fuel / Aδ L_fuel = "
        f"{fd_best.report['fuel'] / ours.report['fuel']:.3f}; JAX devices: {jax.devices()}"
    )
    out = plot([ours, ad, fd_best], init, args.out)
    print(f"plot: {os.fspath(out)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
