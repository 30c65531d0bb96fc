"""Built-in shader programs, one file each, on top of the pipeline (they only use `dirax`).

`BUILTINS` maps each name to its `dirax.Program`; `get(name)` looks one up. A program may
declare `dx.program(..., size=(width, height))`, the size its default parameters are laid out
for (its `default_size`); the others are laid out for `DEFAULT_SIZE`. The seven base shaders
of the ch. 5 smoothing benchmark are registered too, on the plane without parallax
(`dirax.scenes` builds every variant).
"""

from __future__ import annotations

from dirax.dsl.program import DEFAULT_SIZE
from dirax.errors import ProgramLoadError
from dirax.program import Program
from dirax.scenes import SHADER_NAMES, scene
from dirax.shaders.celtic_knot import celtic_knot
from dirax.shaders.circle import circle
from dirax.shaders.gear import gear
from dirax.shaders.mandelbrot import mandelbrot
from dirax.shaders.olympic_rings import olympic_rings
from dirax.shaders.olympic_rings_5 import olympic_rings_5
from dirax.shaders.rectangle import rectangle
from dirax.shaders.ring import ring
from dirax.shaders.rope import rope
from dirax.shaders.siggraph_logo import siggraph_logo
from dirax.shaders.tf_raycast import tf_raycast
from dirax.shaders.tf_raymarch import tf_raymarch
from dirax.shaders.trippy_heart import trippy_heart

BUILTINS: dict[str, Program] = {
    "circle": circle,
    "ring": ring,
    "rectangle": rectangle,
    "olympic_rings": olympic_rings,
    "olympic_rings_5": olympic_rings_5,
    "celtic_knot": celtic_knot,
    "tf_raycast": tf_raycast,
    "tf_raymarch": tf_raymarch,
    "siggraph_logo": siggraph_logo,
    "rope": rope,
    "mandelbrot": mandelbrot,
    "trippy_heart": trippy_heart,
    "gear": gear,
    **{name: scene(name) for name in SHADER_NAMES},
}


def get(name: str) -> Program:
    """The built-in program called `name`."""
    if name not in BUILTINS:
        raise ProgramLoadError(
            f"no built-in program {name!r}; the built-ins are: {', '.join(BUILTINS)}"
        )
    return BUILTINS[name]


def default_size(program: Program) -> tuple[int, int]:
    """The (width, height) a program's defaults are laid out for."""
    return program.default_size


__all__ = [
    "BUILTINS",
    "DEFAULT_SIZE",
    "celtic_knot",
    "circle",
    "default_size",
    "gear",
    "get",
    "mandelbrot",
    "olympic_rings",
    "olympic_rings_5",
    "rectangle",
    "ring",
    "rope",
    "siggraph_logo",
    "tf_raycast",
    "tf_raymarch",
    "trippy_heart",
]
