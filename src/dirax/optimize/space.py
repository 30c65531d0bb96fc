"""The search space of a fit: a program's parameters as one flat, normalised vector.

Between a program (named parameters with declared ranges) and the optimizers (Adam, FD, SPSA,
CMA-ES, ... all work on a flat vector). A component theta_i is optimised as u_i = theta_i /
range_i, range_i its scale (`param_scale`; the dissertation normalises by `args_range`), so one
learning rate suits pixels, angles and colours alike; noise scales of random variables are
already normalised (range 1). Updates are projected back into [lo, hi]. Also here: the view
that renders a program over its own layout at any resolution.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax.numpy as jnp
import numpy as np

from dirax.errors import FitError
from dirax.program import Program
from dirax.random_variables import SCALE_SUFFIX, param_scale

INIT_JITTER = 0.02  # perturbation of repeated `init` starts, in normalised units (x scale)


def layout_size(program: Program) -> tuple[int, int]:
    """The (width, height) a program's defaults are laid out for."""
    return program.default_size


def resampled(program: Program, size: tuple[int, int]) -> Program:
    """`program` drawn over its own layout (`layout_size`) on a grid of `size` samples.

    Sample (i, j) of the new grid reads the original at ((i + 0.5) * W0 / w, (j + 0.5) * H0 /
    h): the same picture at another resolution, parameters unchanged (`Program.derive(size=)`,
    the `transforms.resample` pass). Returns `program` itself when the size is its own."""
    return program.derive(size=size)


@dataclass(frozen=True)
class ParamSpace:
    """Flat layout of a program's parameters: `names[k]`, component `index[k]`."""

    program: Program
    names: tuple[str, ...]
    index: tuple[int, ...]
    lo: np.ndarray
    hi: np.ndarray
    scale: np.ndarray  # theta = u * scale
    default: np.ndarray

    @classmethod
    def of(cls, program: Program) -> ParamSpace:
        names, index, lo, hi, scale, default = [], [], [], [], [], []
        for spec in program.params:
            for i in range(spec.size):
                names.append(spec.name)
                index.append(i)
                lo.append(spec.lo[i])
                hi.append(spec.hi[i])
                noise = spec.name.endswith(SCALE_SUFFIX)
                span = param_scale(program, spec.name, spec.lo[i], spec.hi[i])
                scale.append(1.0 if noise else span)
                default.append(spec.default[i])
        arrays = [np.asarray(a, dtype=np.float64) for a in (lo, hi, scale, default)]
        return cls(program, tuple(names), tuple(index), *arrays)

    @property
    def size(self) -> int:
        return len(self.names)

    def init_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Where random initialisations are drawn: the program's `init_ranges` (name ->
        (lo, hi), per component for vectors) where given, else the declared range; noise
        scales start at their default."""
        lo, hi = self.lo.copy(), self.hi.copy()
        ranges = self.program.init_ranges
        for k, (name, i) in enumerate(zip(self.names, self.index, strict=True)):
            if name.endswith(SCALE_SUFFIX):
                lo[k] = hi[k] = self.default[k]
            elif name in ranges:
                a, b = ranges[name]
                lo[k] = a[i] if isinstance(a, (tuple, list)) else a
                hi[k] = b[i] if isinstance(b, (tuple, list)) else b
        lo, hi = np.maximum(lo, self.lo), np.minimum(hi, self.hi)
        empty = lo > hi  # an init range outside the declared one: use the declared range
        lo[empty], hi[empty] = self.lo[empty], self.hi[empty]
        unbounded = ~np.isfinite(lo) | ~np.isfinite(hi)  # nowhere to draw from: the default
        lo[unbounded] = hi[unbounded] = self.default[unbounded]
        return lo, hi

    def random_inits(self, count: int, rng: np.random.Generator) -> np.ndarray:
        """(count, size) parameter vectors drawn uniformly inside `init_bounds`. Noise scales
        take no draw (they start at their default), so a program with and without random
        variables gets the same starting points from the same seed."""
        lo, hi = self.init_bounds()
        drawn = np.asarray([not n.endswith(SCALE_SUFFIX) for n in self.names])
        out = np.tile(lo, (count, 1))
        out[:, drawn] += (hi - lo)[drawn] * rng.uniform(size=(count, int(drawn.sum())))
        return out

    def inits_from(self, init, count: int, rng: np.random.Generator, jitter=INIT_JITTER):
        """(count, size) starting points from given parameter values (`dx.fit(init=...)`).

        `init` is a dict name -> value or a list of such dicts; restart i starts from
        `init[i % len(init)]`, exactly for the first pass over the list and perturbed (Gaussian,
        `jitter` in normalised units, i.e. times each component's scale) for the repeats.
        Names a dict leaves out are drawn as in `random_inits`; noise scales of a program
        without random variables are ignored. Raises FitError on unknown
        names, wrong sizes or non-finite values."""
        dicts = [init] if isinstance(init, dict) else list(init)
        if not dicts or not all(isinstance(d, dict) for d in dicts):
            raise FitError("init must be a dict of parameter values or a non-empty list of them")
        out = self.random_inits(count, rng)
        sizes = {spec.name: spec.size for spec in self.program.params}
        for d in dicts:
            unknown = sorted(n for n in set(d) - set(sizes) if not n.endswith(SCALE_SUFFIX))
            if unknown:
                raise FitError(
                    f"init names no parameter of {self.program.name!r}: {', '.join(unknown)}; "
                    f"the parameters are: {', '.join(sizes)}"
                )
        for i in range(count):
            values = dicts[i % len(dicts)]
            k = 0
            for spec in self.program.params:
                if spec.name in values:
                    try:
                        v = np.asarray(values[spec.name], dtype=np.float64).reshape(-1)
                    except (TypeError, ValueError):
                        v = np.asarray([np.nan])
                    if v.size != spec.size or not np.all(np.isfinite(v)):
                        raise FitError(
                            f"init value of {spec.name!r} must be {spec.size} finite "
                            f"number(s), got {values[spec.name]!r}"
                        )
                    if i >= len(dicts):
                        v = v + jitter * self.scale[k : k + spec.size] * rng.normal(size=v.size)
                    out[i, k : k + spec.size] = v
                k += spec.size
        return np.clip(out, self.lo, self.hi)

    def to_u(self, theta):
        return theta / self.scale

    def to_theta(self, u):
        return u * jnp.asarray(self.scale, dtype=jnp.float32)

    def project(self, theta):
        """theta clamped into the declared ranges (infinite bounds left open)."""
        return jnp.clip(theta, jnp.asarray(self.lo, jnp.float32), jnp.asarray(self.hi, jnp.float32))

    def to_dict(self, theta) -> dict:
        """Flat vector -> {name: array of its components} (works on jnp and np arrays)."""
        out, k = {}, 0
        for spec in self.program.params:
            out[spec.name] = theta[k : k + spec.size]
            k += spec.size
        return out

    def to_json(self, theta: np.ndarray) -> dict:
        """Flat vector -> {name: float or list}, as `dirax render --params` reads it."""
        out = {}
        for spec, value in zip(
            self.program.params, self.to_dict(np.asarray(theta)).values(), strict=True
        ):
            floats = [float(v) for v in value]
            out[spec.name] = floats if spec.is_vector else floats[0]
        return out

    def from_dict(self, params: dict) -> np.ndarray:
        theta = self.default.copy()
        k = 0
        for spec in self.program.params:
            if spec.name in params:
                theta[k : k + spec.size] = np.asarray(params[spec.name], dtype=np.float64).reshape(
                    -1
                )
            k += spec.size
        return theta
