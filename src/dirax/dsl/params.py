"""Parameter declarations (`dx.param`) and checking the values a user passes for them.

Values arrive as a dict from name to number or sequence; names left out take their defaults.
Unknown names, wrong sizes and non-numbers are errors that say what the program declares;
values outside the declared range only warn, since ranges guide optimizers rather than bound
the math.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass

import numpy as np

from dirax.errors import ParamError, warn_user
from dirax.ir.graph import ParamSpec


class ParamRangeWarning(UserWarning):
    """A parameter value lies outside the range its program declares."""


@dataclass(frozen=True)
class Param:
    """A declaration before it has a name: the default value and the range [lo, hi]."""

    default: tuple[float, ...]
    lo: tuple[float, ...] | None
    hi: tuple[float, ...] | None
    is_vector: bool

    def named(self, name: str) -> ParamSpec:
        n = len(self.default)
        lo = self.lo if self.lo is not None else (-math.inf,) * n
        hi = self.hi if self.hi is not None else (math.inf,) * n
        return ParamSpec(name, n, self.default, lo, hi, self.is_vector)


def _as_floats(value, what: str) -> tuple[tuple[float, ...], bool]:
    array = np.asarray(value, dtype=object)
    if array.ndim > 1:
        raise ParamError(f"{what} must be a number or a flat sequence of numbers, got {value!r}")
    items = array.reshape(-1).tolist()
    out = []
    for item in items:
        if isinstance(item, bool) or not isinstance(item, int | float | np.number):
            raise ParamError(f"{what} must be numbers, got {item!r} ({type(item).__name__})")
        out.append(float(item))
    return tuple(out), array.ndim == 1


def param(default, lo=None, hi=None) -> Param:
    """Declare a parameter: `dx.param(30.0, lo=5, hi=60)` or `dx.param((1, 0.3, 0.2), lo=0, hi=1)`.

    A tuple default makes a vector parameter (read as a `Vec` in the program). `lo`/`hi` may be
    scalars (same for every component) or tuples of the same size.
    """
    values, is_vector = _as_floats(default, "a parameter default")
    if not values or len(values) > 64:
        raise ParamError(f"a parameter has 1 to 64 components, got {len(values)}")

    def bound(b, name):
        if b is None:
            return None
        bs, vec = _as_floats(b, f"the parameter bound {name}")
        if not vec:
            bs = bs * len(values)
        if len(bs) != len(values):
            raise ParamError(
                f"{name}={b!r} has {len(bs)} components, the default has {len(values)}"
            )
        return bs

    lo_t, hi_t = bound(lo, "lo"), bound(hi, "hi")
    if lo_t and hi_t and any(a > b for a, b in zip(lo_t, hi_t, strict=True)):
        raise ParamError(f"a parameter's lo {lo_t} exceeds its hi {hi_t}")
    return Param(values, lo_t, hi_t, is_vector)


def resolve(
    specs: tuple[ParamSpec, ...], values: dict | None, program: str
) -> dict[str, np.ndarray]:
    """Every parameter's value as a float64 array of shape (size,), defaults filled in."""
    values = dict(values or {})
    by_name = {s.name: s for s in specs}
    unknown = [k for k in values if k not in by_name]
    if unknown:
        hints = []
        for k in unknown:
            close = difflib.get_close_matches(str(k), by_name, n=1)
            hints.append(f"{k!r}" + (f" (did you mean {close[0]!r}?)" if close else ""))
        raise ParamError(
            f"program {program!r} has no parameter {', '.join(hints)}; "
            f"its parameters are: {', '.join(by_name) or '(none)'}"
        )
    out = {}
    for spec in specs:
        if spec.name not in values:
            out[spec.name] = np.asarray(spec.default, dtype=np.float64)
            continue
        raw = values[spec.name]
        if hasattr(raw, "shape") and not isinstance(raw, np.ndarray):  # e.g. a jax array
            raw = np.asarray(raw)
        floats, _ = _as_floats(raw, f"parameter {spec.name!r}")
        if len(floats) != spec.size:
            shape = f"a vector of {spec.size}" if spec.is_vector else "one number"
            raise ParamError(
                f"parameter {spec.name!r} of program {program!r} takes {shape}, "
                f"got {len(floats)} value(s): {raw!r}"
            )
        array = np.asarray(floats, dtype=np.float64)
        if not np.all(np.isfinite(array)):
            raise ParamError(f"parameter {spec.name!r} is not finite: {raw!r}")
        outside = (array < np.asarray(spec.lo)) | (array > np.asarray(spec.hi))
        if outside.any():
            shown = floats[0] if not spec.is_vector else list(floats)
            warn_user(
                f"parameter {spec.name!r} = {shown} lies outside its declared range "
                f"[{_fmt(spec.lo)}, {_fmt(spec.hi)}] in program {program!r}",
                ParamRangeWarning,
            )
        out[spec.name] = array
    return out


def _fmt(bound: tuple[float, ...]) -> str:
    return f"{bound[0]:g}" if len(set(bound)) == 1 else str(tuple(bound))
