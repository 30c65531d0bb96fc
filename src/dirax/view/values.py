"""Checking the parameter values the editing page sends (`POST /params` of `dirax view`).

The last step before a save: the browser's request body is parsed as JSON and accepted only
if it is an object mapping declared parameter names to finite numbers (a number for a scalar
parameter, a list of exactly `size` numbers for a vector one) inside the declared [lo, hi].
Nothing in the body is ever evaluated; anything else is a `RejectedValues` naming the problem.
"""

from __future__ import annotations

import json
import math

from dirax.ir.graph import ParamSpec


class RejectedValues(ValueError):
    """The body of a request is not acceptable parameter values; `status` is the HTTP code."""

    def __init__(self, message: str, status: int = 400):
        super().__init__(message)
        self.status = status


def _no_constant(name: str):
    raise RejectedValues(f"{name} is not a number the page may send; send finite numbers only")


def _number(item, what: str) -> float:
    if isinstance(item, bool) or not isinstance(item, int | float):
        kind = "null" if item is None else type(item).__name__
        raise RejectedValues(f"{what} must be a number, got {json.dumps(item)[:40]} ({kind})")
    try:
        value = float(item)
    except OverflowError:
        value = math.inf
    if not math.isfinite(value):
        raise RejectedValues(f"{what} must be a finite number, got {str(item)[:40]}")
    return value


def _components(spec: ParamSpec, raw) -> tuple[float, ...]:
    if spec.is_vector:
        if not isinstance(raw, list) or len(raw) != spec.size:
            got = f"{len(raw)} value(s)" if isinstance(raw, list) else json.dumps(raw)[:40]
            raise RejectedValues(
                f"parameter {spec.name!r} takes a list of {spec.size} numbers, got {got}"
            )
        floats = tuple(_number(v, f"{spec.name}[{i}]") for i, v in enumerate(raw))
    else:
        if isinstance(raw, list):
            raise RejectedValues(f"parameter {spec.name!r} takes one number, got a list")
        floats = (_number(raw, f"parameter {spec.name!r}"),)
    for i, (v, lo, hi) in enumerate(zip(floats, spec.lo, spec.hi, strict=True)):
        if not lo <= v <= hi:
            where = f"{spec.name}[{i}]" if spec.is_vector else spec.name
            raise RejectedValues(f"{where} = {v:g} lies outside its range [{lo:g}, {hi:g}]")
    return floats


def parse_values(body: bytes, specs: tuple[ParamSpec, ...]) -> dict[str, tuple[float, ...]]:
    """The values in a request body, checked against the declarations `specs`: name ->
    components. Names left out keep their values; an empty object is an error."""
    try:
        data = json.loads(body.decode("utf-8"), parse_constant=_no_constant)
    except RejectedValues:
        raise
    except (UnicodeDecodeError, ValueError, RecursionError) as error:
        raise RejectedValues(
            f'the body is not valid JSON ({error}); send an object such as {{"r": 40}}'
        ) from None
    if not isinstance(data, dict):
        raise RejectedValues(
            "the body must be a JSON object mapping parameter names to values, got "
            f"{type(data).__name__}"
        )
    if not data:
        raise RejectedValues("the body names no parameter; send at least one value")
    by_name = {s.name: s for s in specs}
    unknown = [k for k in data if k not in by_name]
    if unknown:
        shown = ", ".join(repr(k[:40]) for k in unknown[:5])
        raise RejectedValues(
            f"unknown parameter name(s) {shown}; the program's parameters are: {', '.join(by_name)}"
        )
    return {name: _components(by_name[name], raw) for name, raw in data.items()}
