"""The boids simulation of ch. 6 §6.5.5.1 (spec §8.5): one step as a dirax program, its NumPy
reference, and the rollouts that give ground truth and the naive baseline.

Sits with the applications (`dirax.learn`), on the DSL and the compile path; `boids_learn`
trains on what it gives. A flock is B = 40 boids, each a 4-vector state (x, y, vx, vy). One
step of size m (m fine steps of δ merged into one) is, for boid i (the "authors' code"
parameters of spec §8.5 [C]; the force formulas are Reynolds' steering, written from the
math because neither the text nor the spec gives them):

    d_ij = p_j − p_i,  r²_ij = |d_ij|²,  j ≠ i
    near_ij  = r²_ij < R²          (R = 15, the neighbour radius)
    close_ij = r²_ij < D²          (D = 10, MIN_DIST)
    steer(u) = limit(MAX_V · u / |u| − v_i, MAX_F)           (0 when no j contributes)
    cohesion  = steer(Σ_near d_ij)          (towards the neighbours' centre)
    alignment = steer(Σ_near v_j)           (towards their mean heading)
    repel     = steer(Σ_close −d_ij / r²_ij) (away, ∝ 1/r)
    border    = MAX_F · (+1 left of −96 / −1 right of 96, likewise y at ±64)
    a_i  = cohesion + 2·repel + alignment + 10·border
    v_i' = limit(v_i + m·a_i, MAX_V),   p_i' = p_i + m·v_i' / 120

with limit(u, c) = u · min(1, c / |u|), MAX_V = 25, MAX_F = 0.5. m = 1 is the fine step δ
(ground truth: m of them); one step with m > 1 is the coarse step (the naive baseline), whose
trace the model reads.

The program runs over a boid-index axis: sample i of axis "boid" (at i + 0.5) is boid
floor(i); the flock's state is the parameters x, y, vx, vy (40 components each), so every
sample sees every boid. The boid's own state is `dx.pick(p.x, i)`, the DSL's gather (a
select chain, a built-in: the trace logs its result only). Its trace (every intermediate of
the all-pairs loop, unsubsampled, as §6.5.5.1 logs "every program trace") is 1405 values
per boid.
"""

from __future__ import annotations

import numpy as np

import dirax as dx

BOIDS = 40
NEIGHBOUR_RADIUS = 15.0
MIN_DIST = 10.0
MAX_SPEED = 25.0
MAX_FORCE = 0.5
ARENA = (96.0, 64.0)  # the arena is [-96, 96] x [-64, 64]
POSITION_SCALE = 1.0 / 120.0  # p += v / 120 per fine step
WEIGHTS = {"cohesion": 1.0, "repel": 2.0, "alignment": 1.0, "border": 10.0}
EPS = 1e-6  # inside |u| = sqrt(u·u + EPS): a zero vector normalises to 0, not NaN
MIN_R2 = 1e-6  # repulsion divides by max(r², MIN_R2): two boids on one spot stay finite
STATE = ("x", "y", "vx", "vy")


def _norm(ux, uy):
    return dx.sqrt(ux * ux + uy * uy + EPS)


def _limit(ux, uy, cap):
    """u · min(1, cap / |u|)."""
    factor = dx.min(1.0, cap / _norm(ux, uy))
    return ux * factor, uy * factor


def _steer(ux, uy, vx, vy, active):
    """limit(MAX_V · u/|u| − v, MAX_F) where `active`, else 0."""
    scale = MAX_SPEED / _norm(ux, uy)
    sx, sy = _limit(ux * scale - vx, uy * scale - vy, MAX_FORCE)
    return dx.select(active, sx, 0.0), dx.select(active, sy, 0.0)


def _border(coordinate, half):
    """MAX_F pushing back inside [-half, half]."""
    inward = dx.select(coordinate < -half, 1.0, dx.select(coordinate > half, -1.0, 0.0))
    return inward * MAX_FORCE


def _state_param(default: float):
    return dx.param((default,) * BOIDS)


@dx.program(
    params={
        "x": _state_param(0.0),
        "y": _state_param(0.0),
        "vx": _state_param(0.0),
        "vy": _state_param(0.0),
        "m": dx.param(1.0, lo=1.0, hi=256.0),
    },
    axes=("boid", "flock"),
    size=(BOIDS, 1),
)
def boids_step(boid, flock, p):
    """One boids step of size m for boid floor(boid): the new (x, y, vx, vy)."""
    me = dx.floor(boid)
    x, y, vx, vy = (dx.pick(getattr(p, name), me) for name in STATE)
    count, cx, cy, ax, ay, rx, ry = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    crowded = 0.0
    for j in range(BOIDS):
        dxj = p.x[j] - x
        dyj = p.y[j] - y
        r2 = dxj * dxj + dyj * dyj
        other = me != j
        near = (r2 < NEIGHBOUR_RADIUS**2) & other
        close = (r2 < MIN_DIST**2) & other
        count = count + dx.select(near, 1.0, 0.0)
        cx = cx + dx.select(near, dxj, 0.0)
        cy = cy + dx.select(near, dyj, 0.0)
        ax = ax + dx.select(near, p.vx[j], 0.0)
        ay = ay + dx.select(near, p.vy[j], 0.0)
        inverse = 1.0 / dx.max(r2, MIN_R2)
        crowded = crowded + dx.select(close, 1.0, 0.0)
        rx = rx - dx.select(close, dxj * inverse, 0.0)
        ry = ry - dx.select(close, dyj * inverse, 0.0)
    coh = _steer(cx, cy, vx, vy, count > 0.5)
    ali = _steer(ax, ay, vx, vy, count > 0.5)
    rep = _steer(rx, ry, vx, vy, crowded > 0.5)
    border = (_border(x, ARENA[0]), _border(y, ARENA[1]))
    w = WEIGHTS
    acc = [
        w["cohesion"] * coh[k]
        + w["repel"] * rep[k]
        + w["alignment"] * ali[k]
        + w["border"] * border[k]
        for k in (0, 1)
    ]
    nvx, nvy = _limit(vx + p.m * acc[0], vy + p.m * acc[1], MAX_SPEED)
    scale = p.m * POSITION_SCALE
    return dx.vec4(x + nvx * scale, y + nvy * scale, nvx, nvy)


# --- the NumPy reference --------------------------------------------------------------------


def _np_limit(u: np.ndarray, cap: float) -> np.ndarray:
    length = np.sqrt((u * u).sum(-1, keepdims=True) + EPS)
    return u * np.minimum(1.0, cap / length)


def _np_steer(u: np.ndarray, v: np.ndarray, active: np.ndarray) -> np.ndarray:
    length = np.sqrt((u * u).sum(-1, keepdims=True) + EPS)
    steer = _np_limit(u * (MAX_SPEED / length) - v, MAX_FORCE)
    return np.where(active[..., None], steer, 0.0)


def _np_acceleration(state: np.ndarray) -> np.ndarray:
    """a_i of the module docstring for states (..., B, 4), all pairs at once."""
    p, v = state[..., :2], state[..., 2:]
    d = p[..., None, :, :] - p[..., :, None, :]  # d[..., i, j] = p_j - p_i
    r2 = (d * d).sum(-1)
    other = ~np.eye(state.shape[-2], dtype=bool)
    near = (r2 < NEIGHBOUR_RADIUS**2) & other
    close = (r2 < MIN_DIST**2) & other
    cohesion = _np_steer((d * near[..., None]).sum(-2), v, near.any(-1))
    alignment = _np_steer((v[..., None, :, :] * near[..., None]).sum(-2), v, near.any(-1))
    push = -d / np.maximum(r2, MIN_R2)[..., None]
    repel = _np_steer((push * close[..., None]).sum(-2), v, close.any(-1))
    half = np.asarray(ARENA)
    border = MAX_FORCE * ((p < -half).astype(float) - (p > half).astype(float))
    w = WEIGHTS
    return (
        w["cohesion"] * cohesion
        + w["repel"] * repel
        + w["alignment"] * alignment
        + w["border"] * border
    )


def numpy_step(state: np.ndarray, m=1.0) -> np.ndarray:
    """The step of size m (a number, or one per leading index) on states (..., B, 4), float64."""
    state = np.asarray(state, dtype=np.float64)
    m = np.asarray(m, dtype=np.float64)[..., None, None]
    velocity = _np_limit(state[..., 2:] + m * _np_acceleration(state), MAX_SPEED)
    position = state[..., :2] + velocity * (m * POSITION_SCALE)
    return np.concatenate([position, velocity], axis=-1)


def initial_states(flocks: int, rng: np.random.Generator, boids: int = BOIDS) -> np.ndarray:
    """(flocks, B, 4) starting states as the authors' code draws them (spec §8.5 [C])."""
    u = rng.uniform(size=(flocks, boids, 2))
    x = ((0.1 + 0.9 * u[..., 0]) * 128.0 - 64.0) * 1.5
    y = (0.1 + 0.9 * u[..., 1]) * 128.0 - 64.0
    v = rng.uniform(-0.25, 0.25, size=(flocks, boids, 2))
    return np.concatenate([x[..., None], y[..., None], v], axis=-1)


def fine_rollout(start: np.ndarray, steps: int, progress=None) -> np.ndarray:
    """(flocks, steps + 1, B, 4) float32: `start` and `steps` fine steps (m = 1) after it, in
    float64 (the ground truth of a step of size m from state t is state t + m)."""
    out = np.empty((start.shape[0], steps + 1, *start.shape[1:]), dtype=np.float32)
    state = np.asarray(start, dtype=np.float64)
    out[:, 0] = state
    for t in range(steps):
        state = numpy_step(state, 1.0)
        out[:, t + 1] = state
        if progress is not None:
            progress(t + 1)
    return out


def permute(states: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The boid indices of each flock in (S, B, ...) permuted independently (augmentation)."""
    order = np.argsort(rng.uniform(size=states.shape[:2]), axis=1)
    return np.take_along_axis(states, order.reshape(*order.shape, *(1,) * (states.ndim - 2)), 1)


# --- the dirax step, batched ----------------------------------------------------------------


def evaluate_flocks(graph, states: np.ndarray, m) -> np.ndarray:
    """Every output of `graph` (`boids_step`'s graph or its trace) for a batch of flocks:
    states (S, B, 4) and step sizes m (a number or (S,)) -> (S, B, C) float32.

    Through the NumPy reference interpreter (`backends.numpy_ref`) with each parameter
    component an (S, 1, 1) column, which broadcasts against the (1, B) sample grid: one pass
    over the graph serves the whole batch. (The JAX backend is exact too, but XLA takes
    minutes to compile the 1400-output trace graph; this takes no compile.)"""
    from dirax.backends.common import run_graph
    from dirax.backends.grid import Grid
    from dirax.backends.numpy_ref import RegionLeaves
    from dirax.ir.ops import DType
    from dirax.ir.semantics import SEMANTICS

    states = np.asarray(states, dtype=np.float32)
    count = len(states)
    m = np.broadcast_to(np.asarray(m, dtype=np.float32).reshape(-1), (count,))
    columns = {name: states[..., k].T.reshape(BOIDS, count, 1, 1) for k, name in enumerate(STATE)}
    columns["m"] = m.reshape(1, count, 1, 1)
    reader = RegionLeaves(Grid((BOIDS, 1)), columns, {}, 0, np.dtype(np.float32))

    def cast(node, value):
        return np.asarray(value, dtype=np.float32) if node.dtype is DType.FLOAT else value

    with np.errstate(all="ignore"):
        values = run_graph(graph, reader, SEMANTICS, cast, free_dead=True)
    out = np.empty((count, BOIDS, len(graph.outputs)), dtype=np.float32)
    for c, node in enumerate(graph.outputs):
        out[:, :, c] = np.broadcast_to(values[node.id], (count, 1, BOIDS))[:, 0]
    return out
