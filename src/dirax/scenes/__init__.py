"""The ch. 5 benchmark scenes: 7 base shaders x 3 geometries x 3 parallax mappings (spec §5.1).

On top of the pipeline, beside `dirax.shaders`: `scene(name, geometry, parallax)` builds one
`dirax.Program` over the pixel axes x, y of a 480 x 320 image with one parameter, `time`
(t in [0, 1], default 0; never smoothed), from three pieces of DSL code run in its trace:

    harness.py   camera, plane / sphere / hyperboloid, the per-pixel `Features`
    parallax.py  none / bumps / ripples (the "safer" parallax offset)
    shaders.py   bricks, checkerboard, circles, color_circles, fire, quadratic_sine, zigzag

A scene program states its own smoothing rules (`smooth_rules`, read by `dx.smooth`): on the
sphere and hyperboloid its geometric features are linearised and its hit mask is exact (see
`harness`); the plane states none. Programs are cached per (name, geometry, parallax, size).
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import cached_property

import dirax as dx
from dirax.errors import ProgramLoadError
from dirax.program import Program
from dirax.scenes.harness import GEOMETRY_FUNCTIONS, LAYOUT, Marks
from dirax.scenes.parallax import PARALLAX_FUNCTIONS
from dirax.scenes.shaders import SHADER_FUNCTIONS

SHADER_NAMES = (
    "bricks",
    "checkerboard",
    "circles",
    "color_circles",
    "fire",
    "quadratic_sine",
    "zigzag",
)
GEOMETRIES = ("plane", "sphere", "hyperboloid")
PARALLAX = ("none", "bumps", "ripples")
BACKGROUND = (0.05, 0.05, 0.07)  # where a ray misses the sphere or hyperboloid

DESCRIPTIONS = {
    "bricks": "bricks in a running bond, mortar lines, a sparse-spectrum Gabor noise grain",
    "checkerboard": "a greyscale checkerboard",
    "circles": "tiled greyscale discs",
    "color_circles": "aperiodic coloured discs",
    "fire": "animated faux fire through a six-colour palette",
    "quadratic_sine": "fract of a sine plus a quadratic that moves with time",
    "zigzag": "a colourful zigzag pattern",
}


class SceneError(ProgramLoadError):
    """An unknown shader, geometry or parallax name (or a bad size) for `scene`."""


class SceneProgram(Program):
    """A benchmark scene: a Program that also states its smoothing rules (`smooth_rules`)."""

    def __init__(self, fn, marks: Marks, shader: str, geometry: str, parallax: str, size):
        name = (
            shader
            if (geometry, parallax) == ("plane", "none")
            else (f"{shader}.{geometry}.{parallax}")
        )
        time = {"time": dx.param(0.0, lo=0.0, hi=1.0)}
        super().__init__(fn, time, ("x", "y"), name, size=size)
        self.marks = marks
        self.shader, self.geometry, self.parallax = shader, geometry, parallax

    # computed on first read (it traces the program); a cached_property stays assignable like
    # ProgramDef's plain attribute (it lives in the instance dict), which mypy does not model
    @cached_property
    def smooth_rules(self) -> Mapping[int, str]:  # type: ignore[override]
        """Node id -> "linear" (a geometric feature) or "exact" (the hit mask)."""
        present = {n.id for n in self.graph.nodes}  # traces the program, filling the marks
        return {i: rule for i, rule in self.marks.rules.items() if i in present}


def _check(kind: str, value, choices) -> None:
    if value not in choices:
        raise SceneError(f"no {kind} {value!r}; the {kind}s are: {', '.join(choices)}")


def _check_size(size) -> tuple[int, int]:
    if size is None:
        return LAYOUT
    ok = isinstance(size, tuple | list) and len(size) == 2
    if not ok or not all(isinstance(v, int) and not isinstance(v, bool) and v > 0 for v in size):
        raise SceneError(f"a scene size is (width, height) in pixels, got {size!r}")
    return (int(size[0]), int(size[1]))


_CACHE: dict[tuple, SceneProgram] = {}


def scene(name: str, geometry: str = "plane", parallax: str = "none", size=None) -> Program:
    """The benchmark program `name` on `geometry` with `parallax` (cached).

    Axes x, y are pixels of a 480 x 320 image (pass `size=(w, h)` for the same picture over a
    w x h grid); the one parameter is `time` in [0, 1]. Raises SceneError for unknown names.
    """
    _check("shader", name, SHADER_NAMES)
    _check("geometry", geometry, GEOMETRIES)
    _check("parallax", parallax, PARALLAX)
    size = _check_size(size)
    key = (name, geometry, parallax, size)
    if key not in _CACHE:
        _CACHE[key] = _build(name, geometry, parallax, size)
    return _CACHE[key]


def _build(name: str, geometry: str, parallax: str, size) -> SceneProgram:
    marks = Marks()
    cast = GEOMETRY_FUNCTIONS[geometry]
    displace = PARALLAX_FUNCTIONS[parallax]
    shade = SHADER_FUNCTIONS[name]

    def fn(x, y, p):
        marks.rules.clear()  # a re-trace records the same nodes again
        surface = cast(x, y, p.time, size, marks)
        color = shade(displace(surface.features))
        if surface.hit is None:
            return color
        return dx.select(surface.hit, color, dx.vec3(*BACKGROUND))

    where = "" if parallax == "none" else f" with {parallax} parallax mapping"
    what = DESCRIPTIONS[name]
    fn.__doc__ = (
        f"{what[0].upper() + what[1:]} on the {geometry}{where}, Phong lit (the ch. 5 "
        f"benchmark). Axes x, y in pixels of {size[0]}x{size[1]}; time in [0, 1]."
    )
    fn.__name__ = name
    return SceneProgram(fn, marks, name, geometry, parallax, size)


def planar_variants() -> list[Program]:
    """The 21 planar benchmark programs, by shader then parallax (each has `.shader` and
    `.parallax`)."""
    return [scene(n, "plane", p) for n in SHADER_NAMES for p in PARALLAX]


def expression_count(program: Program) -> int:
    """The operations (non-leaf IR nodes, after the builder's sharing and constant folding) of
    a program: for a plane scene without parallax, the base shader plus the plane's ~30-op
    harness, comparable to Table 5.2's expression counts."""
    return sum(1 for n in program.graph.nodes if n.src)


__all__ = [
    "GEOMETRIES",
    "PARALLAX",
    "SHADER_NAMES",
    "SceneError",
    "SceneProgram",
    "expression_count",
    "planar_variants",
    "scene",
]
