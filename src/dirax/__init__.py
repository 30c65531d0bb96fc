"""dirax: a compiler for programs whose output jumps.

Write a shader or synth once with `@dx.program`; render it on NumPy or JAX, and differentiate
it (`vjp`, `jax_function`). The public names are listed here and nowhere else.
"""

from dirax.backends.numpy_ref import NonFiniteWarning
from dirax.compile import compile_graph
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
from dirax.optimize import metrics
from dirax.optimize.session import FitInterrupted, FitResult, fit
from dirax.program import Program, program
from dirax.random_variables import clean_params, with_random_variables
from dirax.scenes import SceneError, scene
from dirax.smoothing import smooth
from dirax.tune import TuneError, TuneResult, tune_smoothing


def jax_function(program, width=None, height=None, method="ad", *, shape=None, seed=0):
    """A dirax program as a JAX function of a params dict, with a custom VJP (see jax_api)."""
    from dirax.jax_api import jax_function as make  # JAX loads only when asked for

    return make(program, width, height, method, shape=shape, seed=seed)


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
    "TuneError",
    "TuneResult",
    "UnsupportedOpError",
    "Vec",
    "abs",
    "atan2",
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
    "tune_smoothing",
    "vec2",
    "vec3",
    "vec4",
    "with_random_variables",
]
