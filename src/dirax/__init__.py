"""dirax: a compiler for programs whose output jumps.

Write a shader or synth once with `@dx.program`; render it on NumPy or JAX, and differentiate
it (`vjp`, `jax_function`). The public names are listed here and nowhere else.

The package is a lazy façade (PEP 562): `import dirax` binds nothing but this table, and each
public name is imported from its module on first access, so `import dirax.ir` (or
`dirax.analysis`, `dirax.transforms`, `dirax.dsl`) loads neither JAX nor optax. The
`TYPE_CHECKING` block repeats the table as plain imports for type checkers and editors;
tests/test_package.py checks that the two agree.
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from dirax import audio
    from dirax.backends.numpy_ref import NonFiniteWarning
    from dirax.compile import compile_graph
    from dirax.dsl.choice import choice
    from dirax.dsl.components import eliminate_if_unused
    from dirax.dsl.functions import (
        abs,
        atan2,
        clamp,
        cos,
        cross,
        dot,
        exp,
        floor,
        fract,
        length,
        log,
        max,
        min,
        mix,
        mod,
        normalize,
        pick,
        pow,
        random,
        select,
        sign,
        sin,
        smoothstep,
        sqrt,
        step,
        tan,
        vec2,
        vec3,
        vec4,
    )
    from dirax.dsl.params import ParamRangeWarning, param
    from dirax.dsl.raymarch import RaymarchError, RaymarchingLoop, raymarch
    from dirax.dsl.values import Expr, Vec
    from dirax.errors import (
        DiraxError,
        GradientError,
        IRVerificationError,
        NonFiniteError,
        ParamError,
        ProgramLoadError,
        TraceError,
        UnsupportedOpError,
    )
    from dirax.export import export_glsl, export_glsl_animation
    from dirax.learn.features import TracedProgram, trace
    from dirax.optimize import metrics
    from dirax.optimize.session import FitInterrupted, FitResult, fit
    from dirax.program import Program, program
    from dirax.random_variables import clean_params, with_random_variables
    from dirax.scenes import SceneError, scene
    from dirax.smoothing import smooth
    from dirax.tune import TuneError, TuneResult, tune_smoothing

# module -> the public names it defines (`metrics` is itself a module of dirax.optimize,
# `audio` a subpackage of dirax)
_SOURCES: dict[str, tuple[str, ...]] = {
    "dirax": ("audio",),
    "dirax.backends.numpy_ref": ("NonFiniteWarning",),
    "dirax.compile": ("compile_graph",),
    "dirax.dsl.choice": ("choice",),
    "dirax.dsl.components": ("eliminate_if_unused",),
    "dirax.dsl.functions": (
        "abs",
        "atan2",
        "clamp",
        "cos",
        "cross",
        "dot",
        "exp",
        "floor",
        "fract",
        "length",
        "log",
        "max",
        "min",
        "mix",
        "mod",
        "normalize",
        "pick",
        "pow",
        "random",
        "select",
        "sign",
        "sin",
        "smoothstep",
        "sqrt",
        "step",
        "tan",
        "vec2",
        "vec3",
        "vec4",
    ),
    "dirax.dsl.params": ("ParamRangeWarning", "param"),
    "dirax.dsl.raymarch": ("RaymarchError", "RaymarchingLoop", "raymarch"),
    "dirax.dsl.values": ("Expr", "Vec"),
    "dirax.errors": (
        "DiraxError",
        "GradientError",
        "IRVerificationError",
        "NonFiniteError",
        "ParamError",
        "ProgramLoadError",
        "TraceError",
        "UnsupportedOpError",
    ),
    "dirax.export": ("export_glsl", "export_glsl_animation"),
    "dirax.learn.features": ("TracedProgram", "trace"),
    "dirax.optimize": ("metrics",),
    "dirax.optimize.session": ("FitInterrupted", "FitResult", "fit"),
    "dirax.program": ("Program", "program"),
    "dirax.random_variables": ("clean_params", "with_random_variables"),
    "dirax.scenes": ("SceneError", "scene"),
    "dirax.smoothing": ("smooth",),
    "dirax.tune": ("TuneError", "TuneResult", "tune_smoothing"),
}
_ORIGIN = {name: module for module, names in _SOURCES.items() for name in names}


def __getattr__(name: str) -> Any:
    """Import a public name from its module on first access, then keep it as a plain global."""
    origin = _ORIGIN.get(name)
    if origin is None:
        raise AttributeError(f"module 'dirax' has no attribute {name!r}")
    if origin == __name__:  # a subpackage (`audio`): getattr here would come back to this hook
        value = importlib.import_module(f"{origin}.{name}")
        globals()[name] = value
        return value
    module = importlib.import_module(origin)
    try:
        value = getattr(module, name)
    except AttributeError:  # a submodule (`metrics`): importing it binds it on its package
        value = importlib.import_module(f"{origin}.{name}")
    globals()[name] = value  # later accesses no longer reach this hook
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


class _Package(types.ModuleType):
    """The dirax package, keeping a public name where a submodule shares it.

    Importing the submodule `dirax.program` binds it on the package as `program`, over the
    `@dx.program` decorator; the import system does so by `setattr`, so this hook puts the
    decorator back, as the eager `from dirax.program import program` used to.
    """

    def __setattr__(self, name: str, value: object) -> None:
        if isinstance(value, types.ModuleType) and _ORIGIN.get(name) == value.__name__:
            value = getattr(value, name)
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package


def jax_function(
    program, width=None, height=None, method="ad", *, shape=None, seed=0, assignment="average"
):
    """A dirax program as a JAX function of a params dict, with a custom VJP (see jax_api)."""
    from dirax.jax_api import jax_function as make  # JAX loads only when asked for

    return make(program, width, height, method, shape=shape, seed=seed, assignment=assignment)


__version__ = "0.1.0"

__all__ = [
    "DiraxError",
    "Expr",
    "GradientError",
    "IRVerificationError",
    "NonFiniteError",
    "NonFiniteWarning",
    "ParamError",
    "ParamRangeWarning",
    "Program",
    "ProgramLoadError",
    "RaymarchError",
    "RaymarchingLoop",
    "SceneError",
    "TraceError",
    "TracedProgram",
    "TuneError",
    "TuneResult",
    "UnsupportedOpError",
    "Vec",
    "abs",
    "atan2",
    "audio",
    "choice",
    "clamp",
    "clean_params",
    "compile_graph",
    "cos",
    "cross",
    "dot",
    "eliminate_if_unused",
    "exp",
    "export_glsl",
    "export_glsl_animation",
    "floor",
    "fract",
    "jax_function",
    "length",
    "log",
    "max",
    "metrics",
    "fit",
    "FitResult",
    "FitInterrupted",
    "min",
    "mix",
    "mod",
    "normalize",
    "pick",
    "param",
    "pow",
    "program",
    "random",
    "raymarch",
    "scene",
    "select",
    "sign",
    "sin",
    "smooth",
    "smoothstep",
    "sqrt",
    "step",
    "tan",
    "trace",
    "tune_smoothing",
    "vec2",
    "vec3",
    "vec4",
    "with_random_variables",
]
