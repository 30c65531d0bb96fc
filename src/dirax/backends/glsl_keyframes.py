"""The GLSL backend, part 3: parameters that move with `iTime` through a list of keyframes.

A helper of `glsl_shader.print_shader` (`dirax.export.export_glsl_animation` is the public
entry point). Given one parameter dict per keyframe, every parameter that changes between
keyframes becomes a global variable set at the start of each pixel by `dx_keyframe(iTime)`
from a `const` array of its keyframe values; the others stay named constants.

Time: keyframe k is shown at t = k * seconds_per_key; between two keyframes every moving
parameter is interpolated linearly, p(t) = mix(P[k], P[k + 1], f) with f the fraction of the
way from k to k + 1; the last keyframe is held for `hold` seconds and the animation loops
(period (K - 1) * seconds_per_key + hold). A parameter listed in `jumps[k]` keeps keyframe k's
value until keyframe k + 1 and then jumps (f is replaced by step(1, f)): how a component that
enters at keyframe k + 1 stays out of the picture before it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from dirax.backends.glsl import float_literal
from dirax.errors import DiraxError


@dataclass(frozen=True)
class Keyframes:
    """Parameter values per keyframe (each a dict name -> value, all the program's names),
    the time from one keyframe to the next, how long the last is held, and per segment k the
    names that jump at keyframe k + 1 instead of moving."""

    values: Sequence[Mapping[str, np.ndarray]]
    seconds_per_key: float = 1.0
    hold: float = 1.0
    jumps: Sequence[frozenset[str]] = field(default_factory=tuple)

    def __post_init__(self):
        if len(self.values) < 2:
            raise DiraxError(f"an animation needs 2 or more keyframes, got {len(self.values)}")
        if not (np.isfinite(self.seconds_per_key) and self.seconds_per_key > 0):
            raise DiraxError(f"seconds_per_key must be > 0, got {self.seconds_per_key!r}")
        if not (np.isfinite(self.hold) and self.hold >= 0):
            raise DiraxError(f"hold must be >= 0 seconds, got {self.hold!r}")
        if len(self.jumps) not in (0, len(self.values) - 1):
            raise DiraxError(
                f"jumps lists the names per segment between keyframes: {len(self.values) - 1} "
                f"entries for {len(self.values)} keyframes, got {len(self.jumps)}"
            )

    @property
    def period(self) -> float:
        return (len(self.values) - 1) * self.seconds_per_key + self.hold

    def jumps_at(self, k: int) -> frozenset[str]:
        return frozenset(self.jumps[k]) if self.jumps else frozenset()

    def moving(self, name: str) -> bool:
        first = np.asarray(self.values[0][name], np.float64)
        return any(not np.array_equal(np.asarray(v[name], np.float64), first) for v in self.values)


def _array(slot, items: list[str]) -> str:
    return f"{slot.type}[{len(items)}](" + ", ".join(items) + ")"


def keyframe_parts(slots, keyframes: Keyframes) -> tuple[list[str], str]:
    """(declarations, the dx_keyframe function) for the parameters `slots`: constants for the
    ones that stay put, key arrays and globals for the moving ones."""
    n = len(keyframes.values)
    decls = [
        f"// {n} keyframes, {keyframes.seconds_per_key:g} s apart; the last is held "
        f"{keyframes.hold:g} s, then the animation loops",
        f"const int DX_KEYS = {n};",
        f"const float DX_SECONDS_PER_KEY = {float_literal(keyframes.seconds_per_key)};",
        f"const float DX_PERIOD = {float_literal(keyframes.period)};",
    ]
    sets = []
    for s in slots:
        name = s.spec.name
        if not keyframes.moving(name):
            value = s.literal(keyframes.values[0][name])
            decls.append(f"const {s.type} {s.name}{s.array} = {value};  {s.comment()}")
            continue
        if s.array:
            raise DiraxError(
                f"parameter {name!r} has {s.spec.size} components and changes between "
                "keyframes; GLSL ES 3.0 has no arrays of arrays, so it cannot be keyframed"
            )
        keys = [s.literal(v[name]) for v in keyframes.values]
        decls.append(f"const {s.type} {s.name}_keys[{n}] = {_array(s, keys)};")
        jumps = [name in keyframes.jumps_at(k) for k in range(n - 1)]
        fraction = "f"
        if any(jumps):
            flags = ", ".join("1.0" if j else "0.0" for j in jumps)
            decls.append(f"const float {s.name}_jumps[{n - 1}] = float[{n - 1}]({flags});")
            fraction = f"mix(f, step(1.0, f), {s.name}_jumps[k])"
        decls.append(f"{s.type} {s.name};  {s.comment()}, set by dx_keyframe")
        sets.append(f"    {s.name} = mix({s.name}_keys[k], {s.name}_keys[k + 1], {fraction});")
    function = "\n".join(
        [
            "// the moving parameters at time t (seconds): linear from one keyframe to the next",
            "void dx_keyframe(float t) {",
            "    float u = min(mod(t, DX_PERIOD) / DX_SECONDS_PER_KEY, float(DX_KEYS - 1));",
            "    int k = min(int(u), DX_KEYS - 2);",
            "    float f = u - float(k);",
            *sets,
            "}",
        ]
    )
    return decls, function
