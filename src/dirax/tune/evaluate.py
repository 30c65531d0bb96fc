"""Scoring a variant: its error against the ground truth and its run time, both relative to
the unsmoothed program (spec §5.2). The fitness function of the genetic search.

Part of `dirax.tune`, between the variants (`variants.py`) and the search (`genetic.py`). For
each variant: the compile path (`dirax.compile.transform_graph`) runs the smoothing transform
(`transforms.smooth`) to build its graph, `truth.point_graph` makes it readable at scattered
points, and the compile path lowers it (`lower_graph`, JAX) once for a row of W x H samples.
That one compiled function serves both measurements:

- error: evaluated at the N random (x, y, t) points of the tuning ground truth (padded into
  the row); the RMS of `truth.rms_error`. MC nodes draw with a fixed seed, so the error is a
  deterministic function of the variant.
- time: evaluated over every pixel centre of a W x H image at one time, timed by
  `timing.time_call` (compiled, warmed up, repeated until >= 0.2 s), and divided by the
  unsmoothed program's time measured right after it (on shared cores the load changes over
  a tuning run: a baseline timed once at the start made a near-plain variant 2.9x).

Two timing harnesses (`harness`): "jax" as above, and "gl" (`tune.gl`, the default when a
headless GL context can be made): every variant is timed as its GLSL ES 3.0 shader over the
W x H frame, supersampling as a loop in the plain program's shader, and its error is read
from the NumPy reference at the points (float32, as JAX), so no variant is compiled by XLA.

A variant whose transform or evaluation fails, or whose smoothed graph exceeds `max_nodes`
(the per-individual limit that stands in for the spec's 8-minute timeout: compiling is the
slow step and grows with the graph), scores error 1e4 and time 1e6 (relative units).
"""

from __future__ import annotations

import hashlib
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from dirax.compile import CompileOptions, lower_graph, transform_graph
from dirax.dsl.params import resolve
from dirax.smoothing import constant_rho
from dirax.transforms.smooth import SmoothOptions
from dirax.tune import truth as T
from dirax.tune.timing import time_call
from dirax.tune.variants import Space, Variant

FAILED_ERROR = 1e4
FAILED_TIME = 1e6
MAX_NODES = 60_000
SS_MAX_SAMPLES = 2048
MC_SEED = 7  # the per-pixel random numbers of MC nodes while tuning


@dataclass(frozen=True)
class Score:
    """One measured variant. error and time are relative to the unsmoothed program."""

    error: float
    time: float
    error_abs: float
    seconds: float
    nodes: int = 0
    failure: str | None = None

    @property
    def ok(self) -> bool:
        return self.failure is None


def default_timer(fn: Callable[[], object], work: int) -> float:
    """Measured seconds per call (`work`, the nodes evaluated per sample, is for stubs)."""
    return time_call(fn)


class Evaluator:
    """Scores variants of one program at one image size (see the module docstring)."""

    def __init__(
        self,
        program,
        space: Space,
        size: tuple[int, int] = (480, 320),
        *,
        sigma: float = 0.5,
        points: int = T.TRUTH_POINTS,
        truth_samples: int = T.TRUTH_SAMPLES,
        seed: int = T.ERROR_SEED,
        cache_dir=None,
        timer: Callable[[Callable[[], object], int], float] | None = None,
        max_nodes: int = MAX_NODES,
        harness: str = "auto",
        gl_min_seconds: float | None = None,
    ):
        import jax.numpy as jnp

        from dirax.tune.gl import harness_for

        self.program, self.space, self.graph = program, space, space.graph
        width, height = size
        self.size, self.sigma, self.max_nodes = (width, height), float(sigma), max_nodes
        self.sigmas = (self.sigma,) * len(self.graph.axes)
        self.timer = timer or default_timer
        # a stub timer stands in for the JAX measurement; otherwise GL when there is a context
        self.harness = "jax" if timer is not None else harness_for(harness)
        self._gl = None
        self.gl_min_seconds = gl_min_seconds  # None: `timing.MIN_SECONDS`, as the JAX timer
        self.params = resolve(program.params, None, program.name)
        self.params_j = {k: jnp.asarray(v, jnp.float32) for k, v in self.params.items()}
        time_specs = [p for p in self.graph.params if p.name == T.TIME_PARAM and p.size == 1]
        self.time_param = T.TIME_PARAM if time_specs else None
        t0 = float(self.params[T.TIME_PARAM][0]) if self.time_param else None
        self.length = int(np.prod(self.size))
        self.pixels = T.pixel_points(self.size, t0)
        self.pixel_inputs = {
            k: jnp.asarray(v) for k, v in self.pixels.inputs(self.length, self.time_param).items()
        }
        self.points = T.random_points(self.size, points, seed, self.time_param is not None)
        self.cache_dir = cache_dir
        self._rho_table: dict[int, float] | None = None  # node id -> constant rho, built once
        self.scores: dict[Variant, Score] = {}
        self.base_fn = self._compile(self.graph)
        key = f"{self._cache_key()}_p{points}_s{truth_samples}"
        path = None if cache_dir is None else cache_dir / f"truth_{key}_seed{seed}.npy"
        self.truth = T.cached(
            path,
            lambda: T.jittered_mean(
                self._evaluator(self.base_fn),
                self.points,
                truth_samples,
                sigma,
                seed + 1,
                4 * self.length,
            ),
        )
        base = self._evaluator(self.base_fn)(self.points)
        self.reference_error = T.rms_error(base, self.truth)
        self.reference_seconds = self._baseline_now()

    def _cache_key(self) -> str:
        """What a cached ground truth depends on: the program's structure, the size, σ and the
        parameter values (a changed default must not reuse an old truth)."""
        values = repr(sorted((k, tuple(np.ravel(v).tolist())) for k, v in self.params.items()))
        digest = hashlib.sha256(values.encode()).hexdigest()[:12]
        w, h = self.size
        return f"{self.space.fingerprint}_{w}x{h}_sigma{self.sigma:g}_params{digest}"

    # --- compiled functions -------------------------------------------------------------------
    def _compile(self, graph):
        return lower_graph(T.point_graph(graph, self.time_param), (self.length, 1))

    def _evaluator(self, fn, seed: int = MC_SEED):
        """points -> (C, len(points)) values of a compiled point graph, a row at a time."""

        def run(points: T.Points) -> np.ndarray:
            parts = []
            for start in range(0, len(points), self.length):
                stop = min(start + self.length, len(points))
                chunk = T.Points(
                    tuple(c[start:stop] for c in points.coords),
                    None if points.time is None else points.time[start:stop],
                )
                fields, _ = fn(self.params, chunk.inputs(self.length, self.time_param), seed)
                parts.append(np.asarray(fields)[:, 0, : stop - start])
            return np.concatenate(parts, axis=1)

        return run

    def _timed(self, fn):
        seed = np.uint32(MC_SEED)
        return lambda: fn(self.params_j, self.pixel_inputs, seed)

    def gl_timer(self):
        """The GL harness of this program and size (`tune.gl.GLTimer`), made on first use."""
        if self._gl is None:
            from dirax.tune.gl import GLTimer
            from dirax.tune.timing import MIN_SECONDS

            least = MIN_SECONDS if self.gl_min_seconds is None else self.gl_min_seconds
            self._gl = GLTimer(self.size, self.params, self.sigma, least)
        return self._gl

    def _numpy_values(self, graph) -> np.ndarray:
        """(C, N) values of `graph` at the error points on the NumPy reference (float32)."""
        return T.numpy_values(graph, self.points, self.params, self.time_param, MC_SEED)

    def error_of(self, variant: Variant) -> float:
        """The variant's error relative to no AA, not timed and not kept (for attributing the
        residual: the error of a variant with some nodes' rules swapped)."""
        graph = self.smoothed_graph(variant)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            if self.harness == "gl":
                values = self._numpy_values(graph)
            else:
                values = self._evaluator(self._compile(graph))(self.points)
        return T.rms_error(values, self.truth) / max(self.reference_error, 1e-12)

    def time_in(self, harness: str, variant: Variant | None = None, samples: int = 0) -> float:
        """Seconds per W x H image in `harness` ("gl" or "jax", whichever this evaluator
        scores with) of a variant (None: the plain program), or of the plain program's
        `samples`-sample supersampling: the other harness's side of a comparison."""
        graph = self.graph if variant is None else self.smoothed_graph(variant)
        if harness == "gl":
            return self.gl_timer().seconds(graph, samples, keep=graph is self.graph)
        if samples:
            run = self._supersampler()
            return self.timer(lambda: run(self.params_j, self.pixel_inputs, samples, 12), 0)
        fn = self.base_fn if variant is None else self._compile(graph)
        return self.timer(self._timed(fn), len(graph.nodes))

    # --- variants -----------------------------------------------------------------------------
    def smoothed_graph(self, variant: Variant):
        rules = self.space.node_rules(variant)
        table = None
        if any(r.rho == "constant" for r in rules.values()):
            if self._rho_table is None:
                self._rho_table = constant_rho(self.graph, self.size, self.params)
            table = self._rho_table
        options = SmoothOptions(sigma=self.sigmas, rule="none", rules=rules, rho_table=table)
        with warnings.catch_warnings():  # MC fallbacks are part of the variant, not news
            warnings.simplefilter("ignore")
            # each variant once (scores are kept): not the per-program compile cache
            return transform_graph(
                self.graph, CompileOptions(transform="smooth", smoothing=options)
            )

    def score(self, variant: Variant) -> Score:
        """The variant's score (cached: each variant is measured once per tuning run)."""
        if variant not in self.scores:
            self.scores[variant] = self._measure(variant)
        return self.scores[variant]

    def _measure(self, variant: Variant) -> Score:
        try:
            graph = self.smoothed_graph(variant)
            nodes = len(graph.nodes)
            if nodes > self.max_nodes:
                return self._failed(f"smoothed graph has {nodes} nodes > {self.max_nodes}", nodes)
            gl = self.harness == "gl"
            fn = None if gl else self._compile(graph)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                values = self._numpy_values(graph) if gl else self._evaluator(fn)(self.points)
            bad = int(np.size(values) - np.count_nonzero(np.isfinite(values)))
            if bad:  # a variant that draws NaN is broken, not "black" (rms_error reads NaN as 0)
                return self._failed(f"non-finite output at {bad} of the error points", nodes)
            error = T.rms_error(values, self.truth)
            seconds = self.gl_timer().seconds(graph) if gl else self.timer(self._timed(fn), nodes)
        except Exception as failure:  # any failure of one variant must not end the search
            return self._failed(f"{type(failure).__name__}: {failure}", 0)
        return Score(
            error / max(self.reference_error, 1e-12),
            seconds / self._baseline_now(),
            error,
            seconds,
            nodes,
        )

    def _baseline_now(self) -> float:
        """The unsmoothed program's time per image, measured again now (paired timing)."""
        if self.harness == "gl":
            return self.gl_timer().seconds(self.graph, keep=True)
        return self.timer(self._timed(self.base_fn), len(self.graph.nodes))

    def _failed(self, why: str, nodes: int) -> Score:
        return Score(FAILED_ERROR, FAILED_TIME, FAILED_ERROR, FAILED_TIME, nodes, why)

    def image(self, variant: Variant | None, seed: int = MC_SEED) -> np.ndarray:
        """The W x H render of a variant (None: the unsmoothed program), (H, W[, C])."""
        fn = self.base_fn if variant is None else self._compile(self.smoothed_graph(variant))
        return self._as_image(self._evaluator(fn, seed)(self.pixels))

    def _as_image(self, values: np.ndarray) -> np.ndarray:
        w, h = self.size
        img = values.reshape(values.shape[0], h, w)
        return img[0] if self.program.output_size == 0 else np.moveaxis(img, 0, -1)

    # --- baselines ----------------------------------------------------------------------------
    def supersampling(self, counts, max_call_seconds: float = 2.0) -> list[dict]:
        """Jittered supersampling with n samples per pixel, for each n in `counts` (ascending):
        error at the tuning points and time per image, relative to no AA. Stops before an n
        whose image would take longer than `max_call_seconds` (estimated from the last one)."""
        run = self._supersampler()
        out = []
        last = None
        for n in counts:
            if last is not None and last * n / out[-1]["n"] > max_call_seconds:
                break
            pts = self.points.inputs(self.length, self.time_param)
            values = np.asarray(run(self.params_j, pts, n, 11))[:, 0, : len(self.points)]
            error = T.rms_error(values, self.truth)

            def call(n=n):
                return run(self.params_j, self.pixel_inputs, n, 12)

            if self.harness == "gl":
                seconds = self.gl_timer().seconds(self.graph, int(n))
            else:
                seconds = self.timer(call, n * len(self.graph.nodes))
            baseline = self._baseline_now()
            last = seconds
            out.append(
                {
                    "n": int(n),
                    "error": error / max(self.reference_error, 1e-12),
                    "time": seconds / baseline,
                    "error_abs": error,
                    "seconds": seconds,
                }
            )
        return out

    def _supersampler(self):
        """A jitted `run(params, inputs, n, seed)`: the mean of the program over n jittered
        copies of every sample. The jitter is one pattern of SS_MAX_SAMPLES Gaussian offsets
        (σ px per axis) drawn from `seed` and shared by every pixel, as a supersampling
        renderer uses a fixed sample pattern: the cost is n evaluations of the program, with
        no per-pixel random-number generation."""
        import jax
        import jax.numpy as jnp

        fn, k = self.base_fn, len(self.graph.axes)
        names = [T.AXIS_INPUT.format(a) for a in range(k)]
        channels = max(1, self.program.output_size)
        patterns: dict[int, np.ndarray] = {}

        @jax.jit
        def loop(params, inputs, n, offsets):
            def body(i, acc):
                moved = dict(inputs)
                for a, name in enumerate(names):
                    moved[name] = inputs[name] + offsets[i, a]
                fields, _ = fn(params, moved, jnp.uint32(0))
                return acc + fields

            zero = jnp.zeros((channels, 1, self.length), jnp.float32)
            return jax.lax.fori_loop(0, n, body, zero) / n

        def run(params, inputs, n, seed):
            if n > SS_MAX_SAMPLES:
                raise ValueError(f"supersampling takes at most {SS_MAX_SAMPLES} samples")
            if seed not in patterns:
                rng = np.random.default_rng(seed)
                patterns[seed] = (self.sigma * rng.standard_normal((SS_MAX_SAMPLES, k))).astype(
                    np.float32
                )
            return loop(params, inputs, n, patterns[seed])

        return run

    def truth_image(self, spp: int = T.IMAGE_SPP) -> np.ndarray:
        """The ground-truth W x H image: `spp` Gaussian-jittered samples per pixel (cached)."""
        w, h = self.size
        key = f"{self._cache_key()}_spp{spp}"
        path = None if self.cache_dir is None else self.cache_dir / f"image_{key}.npy"

        def compute():
            run = self._supersampler()
            values = np.asarray(run(self.params_j, self.pixel_inputs, spp, 13))[:, 0]
            return self._as_image(values)

        return T.cached(path, compute)

    def supersampled_image(self, n: int) -> np.ndarray:
        run = self._supersampler()
        return self._as_image(np.asarray(run(self.params_j, self.pixel_inputs, n, 14))[:, 0])
