"""Ground truth, the error metric and the supersampling baseline of the smoothing tuner.

Part of `dirax.tune` (spec §5.2-5.3). Everything here evaluates a graph at *arbitrary*
points (x, y, t) rather than on the pixel grid: `point_graph` rewrites the graph's axis
leaves (and the `time` parameter, when the program has one) into per-sample INPUT fields,
and the JAX backend evaluates it over a 1-row grid of as many samples as there are points.

- Ground truth at a point is the mean of the program over Gaussian-jittered positions
  (σ = 0.5 px in x and y; t is not jittered, spec §8 item 17): N = 100 random points with
  10 000 samples each for tuning, whole images at high spp for figures. Both are cached as
  .npy files keyed by the program fingerprint, size, counts and seed.
- The error is the RMS over points and channels of the difference of values clamped to
  [0, 1], NaN counted as 0. Program outputs are taken to be display (sRGB) values already,
  as `dirax render` writes them, so no colour conversion is applied.
- `numpy_values` evaluates a graph at points on the NumPy reference instead (the GL timer's
  errors: no compile).
- Supersampling with n samples is the program averaged over n jittered positions per pixel,
  one jitted loop (n is a runtime argument, so one compile serves every n).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dirax.backends import numpy_ref
from dirax.ir.graph import Graph, copy_into
from dirax.ir.node import GraphBuilder
from dirax.ir.ops import Op
from dirax.ir.regions import without_loops
from dirax.ir.verify import verify
from dirax.tune.variants import TuneError

TIME_PARAM = "time"
AXIS_INPUT = "__tune_axis{}"
TIME_INPUT = "__tune_time"
TRUTH_POINTS = 100
TRUTH_SAMPLES = 10_000
IMAGE_SPP = 1000
ERROR_SEED = 1  # the points and jitter of the tuning ground truth (spec §5.2: "error seed 1")


def point_graph(graph: Graph, time_param: str | None) -> Graph:
    """`graph` with every AXIS leaf (and the scalar `time_param`) read from an INPUT field."""
    if any(n.op is Op.NEIGHBOR for n in graph.nodes):
        raise TuneError(
            f"graph {graph.name!r} reads neighbouring samples; the tuner evaluates programs at "
            "scattered points and cannot tune it"
        )
    b = GraphBuilder()

    def leaf(node):
        if node.op is Op.AXIS:
            return b.leaf(Op.INPUT, AXIS_INPUT.format(node.arg))
        if node.op is Op.PARAM and node.arg == (time_param, 0):
            return b.leaf(Op.INPUT, TIME_INPUT)
        return None

    new = copy_into(b, graph, leaf)
    names = [AXIS_INPUT.format(a) for a in range(len(graph.axes))]
    if time_param is not None:
        names.append(TIME_INPUT)
    return verify(
        Graph(
            f"{graph.name}.points",
            tuple(new[o.id] for o in graph.outputs),
            graph.axes,
            graph.params,
            graph.output_names,
            inputs=tuple(graph.inputs) + tuple(names),
            record=without_loops(graph.record),  # scored forward only: no loop gradients
        )
    )


def numpy_values(graph: Graph, points, params, time_param: str | None, seed: int) -> np.ndarray:
    """(C, len(points)) values of `graph` at `points` on the NumPy reference backend (float32,
    as JAX computes them; RANDOM from `seed`): the GL timer's errors, with no XLA compile."""
    n = len(points)
    fields = numpy_ref.evaluate(
        point_graph(graph, time_param), (n, 1), params, points.inputs(n, time_param), seed=seed
    ).fields
    return np.stack([np.asarray(f).reshape(-1)[:n] for f in fields])


@dataclass(frozen=True)
class Points:
    """Sample positions: coordinates per axis (pixels) and the time of each sample."""

    coords: tuple[np.ndarray, ...]
    time: np.ndarray | None

    def __len__(self) -> int:
        return len(self.coords[0])

    def inputs(self, length: int, time_param: str | None) -> dict[str, np.ndarray]:
        """The INPUT fields of a point graph evaluated over `length` samples (padded by
        repeating the last point), laid out as a (1, length) array."""
        n = len(self)
        if n > length:
            raise ValueError(f"{n} points do not fit {length} samples")

        def field(v):
            out = np.empty(length, dtype=np.float32)
            out[:n] = v
            out[n:] = v[-1] if n else 0.0
            return out.reshape(1, length)

        fields = {AXIS_INPUT.format(a): field(c) for a, c in enumerate(self.coords)}
        if time_param is not None:
            fields[TIME_INPUT] = field(self.time)
        return fields

    def jittered(self, rng: np.random.Generator, sigma: float) -> Points:
        return Points(
            tuple(c + sigma * rng.standard_normal(len(c)) for c in self.coords), self.time
        )

    def repeat(self, k: int) -> Points:
        t = None if self.time is None else np.repeat(self.time, k)
        return Points(tuple(np.repeat(c, k) for c in self.coords), t)


def random_points(size: tuple[int, ...], n: int, seed: int, with_time: bool) -> Points:
    """n uniform points over [0, size) per axis, and t uniform in [0, 1]."""
    rng = np.random.default_rng(seed)
    coords = tuple(rng.uniform(0.0, s, n) for s in size)
    return Points(coords, rng.uniform(0.0, 1.0, n) if with_time else None)


def pixel_points(size: tuple[int, int], time: float | None) -> Points:
    """Every pixel centre of a W x H image, row by row."""
    w, h = size
    ys, xs = np.mgrid[0:h, 0:w]
    t = None if time is None else np.full(w * h, float(time))
    return Points((xs.ravel() + 0.5, ys.ravel() + 0.5), t)


def clamp(values: np.ndarray) -> np.ndarray:
    return np.clip(np.nan_to_num(np.asarray(values, np.float64), nan=0.0), 0.0, 1.0)


def rms_error(estimate: np.ndarray, truth: np.ndarray) -> float:
    """L² (RMS) over points and channels of values clamped to [0, 1], NaN as 0 (spec §5.2)."""
    d = clamp(estimate) - clamp(truth)
    return float(np.sqrt(np.mean(d * d)))


def pixel_error_map(estimate: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Per-pixel RMS over channels, for heat maps: (H, W, C) or (H, W) -> (H, W)."""
    d = clamp(estimate) - clamp(truth)
    return np.sqrt(d * d if d.ndim == 2 else np.mean(d * d, axis=-1))


def cached(path: Path | None, compute) -> np.ndarray:
    """np.load(path) if it exists, else compute(), saved to path (when given)."""
    if path is not None and path.is_file():
        return np.load(path)
    value = np.asarray(compute())
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp.npy")
        np.save(tmp, value)
        tmp.replace(path)
    return value


def jittered_mean(evaluate, points: Points, samples: int, sigma: float, seed: int, chunk: int):
    """Mean over `samples` Gaussian-jittered copies of each point, about `chunk` samples per
    call of `evaluate(points) -> (C, len(points))`."""
    rng = np.random.default_rng(seed)
    per_chunk = max(1, chunk // max(1, len(points)))
    total = None
    done = 0
    while done < samples:
        k = min(per_chunk, samples - done)
        batch = points.repeat(k).jittered(rng, sigma)
        values = evaluate(batch).reshape(-1, len(points), k).sum(axis=-1)
        total = values.astype(np.float64) if total is None else total + values
        done += k
    if total is None:
        raise ValueError(f"jittered_mean needs samples >= 1, got {samples}")
    return total / samples
