"""Parameter declarations (`dx.param`) and checking the values a user passes for them.

A declaration may also say where a fit draws random starts (`init=(lo, hi)`) and the
parameter's natural scale (`scale=`: the unit the optimizer normalises by and random variables
jitter by); neither changes what the program computes.

Values arrive as a dict from name to number or sequence; names left out take their defaults.
Unknown names, wrong sizes and non-numbers are errors that say what the program declares;
values outside the declared range only warn, since ranges guide optimizers rather than bound
the math; a declaration whose own default is NaN or outside its range is refused.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from dirax.errors import ParamError, warn_user
from dirax.ir.graph import ParamSpec


class ParamRangeWarning(UserWarning):
    """A parameter value lies outside the range its program declares."""


Bound = float | tuple[float, ...]  # one number for every component, or one per component


@dataclass(frozen=True)
class Param:
    """A declaration before it has a name: the default value and the range [lo, hi], and the
    fit's hints: where random starts are drawn (`init`, else the range) and the natural scale
    (`scale`, else hi - lo)."""

    default: tuple[float, ...]
    lo: tuple[float, ...] | None
    hi: tuple[float, ...] | None
    is_vector: bool
    init: tuple[Bound, Bound] | None = None
    scale: float | None = None

    def hinted(self, init=None, scale=None) -> Param:
        """This declaration with the fit hints `init=(lo, hi)` and `scale=` (None: unchanged)."""
        size = len(self.default)
        init = self.init if init is None else _init_range(init, size)
        scale = self.scale if scale is None else _scale(scale)
        return dataclasses.replace(self, init=init, scale=scale)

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


def param(default, lo=None, hi=None, *, init=None, scale=None) -> Param:
    """Declare a parameter: `dx.param(30.0, lo=5, hi=60)` or `dx.param((1, 0.3, 0.2), lo=0, hi=1)`.

    A tuple default makes a vector parameter (read as a `Vec` in the program). `lo`/`hi` may be
    scalars (same for every component) or tuples of the same size. `init=(lo, hi)` (bounds as
    for `lo`/`hi`) is where a fit draws random starts, `scale` (> 0) the parameter's natural
    unit for the optimizer and for random variables, e.g. 200 px for a ring centre whose range
    spans the whole image.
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
    _check_declared(values, lo_t, hi_t, default)
    return Param(values, lo_t, hi_t, is_vector).hinted(init=init, scale=scale)


def _check_declared(values, lo_t, hi_t, default) -> None:
    """Refuse a declaration no value could satisfy: a NaN or infinite default, a NaN bound,
    lo > hi, or a default outside [lo, hi] (ranges guide optimizers, which start from the
    default, so a default outside them is a typo, not a choice)."""
    shown = default if isinstance(default, int | float) else tuple(values)
    if not all(math.isfinite(v) for v in values):
        raise ParamError(f"dx.param({shown!r}): a parameter's default must be finite numbers")
    for name, bound in (("lo", lo_t), ("hi", hi_t)):
        if bound is not None and any(math.isnan(b) for b in bound):
            raise ParamError(f"dx.param({shown!r}, {name}=...): a bound is NaN, got {bound}")
    if lo_t and hi_t and any(a > b for a, b in zip(lo_t, hi_t, strict=True)):
        raise ParamError(f"a parameter's lo {lo_t} exceeds its hi {hi_t}")
    lo_all = lo_t or (-math.inf,) * len(values)
    hi_all = hi_t or (math.inf,) * len(values)
    outside = [
        i for i, (v, a, b) in enumerate(zip(values, lo_all, hi_all, strict=True)) if not a <= v <= b
    ]
    if outside:
        i = outside[0]
        which = f" (component {i})" if len(values) > 1 else ""
        raise ParamError(
            f"dx.param({shown!r}): the default{which} {values[i]:g} lies outside its declared "
            f"range [{lo_all[i]:g}, {hi_all[i]:g}]; move the default inside the range or widen it"
        )


def _init_range(init, size: int) -> tuple[Bound, Bound]:
    """`init` = (lo, hi), each a number or `size` numbers, as floats (the shape kept)."""
    if not isinstance(init, tuple | list) or len(init) != 2:
        raise ParamError(f"init is a pair (lo, hi), got {init!r}")
    bounds = []
    for bound in init:
        floats, is_vector = _as_floats(bound, "an init bound")
        if is_vector and len(floats) != size:
            raise ParamError(f"init bound {bound!r} has {len(floats)} components, not {size}")
        bounds.append(floats if is_vector else floats[0])
    lo, hi = (np.broadcast_to(np.asarray(b, dtype=np.float64), (size,)) for b in bounds)
    if np.any(lo > hi):
        raise ParamError(f"init lo {bounds[0]} exceeds its hi {bounds[1]}")
    return bounds[0], bounds[1]


def _scale(scale) -> float:
    ok = isinstance(scale, int | float | np.number) and not isinstance(scale, bool)
    if not ok or not (math.isfinite(scale) and scale > 0):
        raise ParamError(f"a parameter's scale is a finite number > 0, got {scale!r}")
    return float(scale)


def resolve(
    specs: tuple[ParamSpec, ...], values: dict | None, program: str
) -> dict[str, np.ndarray]:
    """Every parameter's value as a float64 array of shape (size,), defaults filled in."""
    if values is not None and not isinstance(values, Mapping):
        raise ParamError(
            f"parameter values of program {program!r} are a dict from name to value, e.g. "
            f"{{{', '.join(repr(s.name) + ': ...' for s in specs[:2])}}}; got a "
            f"{type(values).__name__}: {_short(values)}"
        )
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


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."
