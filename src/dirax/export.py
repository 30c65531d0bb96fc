"""Exporting a program for other tools: `export_glsl` (Shadertoy or GLSL ES 3.0 text) and
`export_glsl_animation` (the same, its parameters moving through keyframes with iTime).

Sits on top of the pipeline, beside `dirax.program`: it takes the forward graph from the one
compile path, checks the parameter values and the program's layout size, and hands them to the
GLSL backend (`dirax.backends.glsl_shader`). Components removed with `program.without(...)`
are not in the graph, so they do not appear in the shader. A smoothed program (`dx.smooth`)
exports its smoothed graph: the antialiased shader, one sample per pixel.
"""

from __future__ import annotations

from dirax.backends.glsl_keyframes import Keyframes
from dirax.backends.glsl_shader import print_shader, uniform_values
from dirax.compile import compile_graph
from dirax.dsl.params import resolve
from dirax.errors import ParamError, check_seed


def _layout(program) -> tuple[int, int]:
    return getattr(program, "program", program).default_size  # a smoothed one: its source


def _graph(program, values):
    """The forward graph to print: a smoothed program's smoothed graph (its constant-ρ pass,
    if any, measured over the layout size), else the traced one."""
    from dirax.smoothing import SmoothedProgram

    if isinstance(program, SmoothedProgram):
        return program.graph(_layout(program), values)
    return compile_graph(program)


def export_glsl(program, params=None, flavour: str = "shadertoy", *, seed: int = 0) -> str:
    """`program` as GLSL source: `flavour="shadertoy"` gives a `mainImage` to paste into
    Shadertoy with `params` (names left out take defaults) written in as named constants;
    `"es300"` a GLSL ES 3.0 fragment shader with one uniform per parameter (values from
    `glsl_uniforms`). The picture fills the canvas at any resolution; edit its `animate`
    function to animate it. Raises UnsupportedOpError naming every op GLSL cannot print.
    `program` may be a smoothed program (`dx.smooth(...)`): its antialiased version."""
    values = resolve(program.params, params, program.name)
    graph = _graph(program, values)
    return print_shader(graph, _layout(program), values, flavour, check_seed(seed))


def glsl_uniforms(program, params=None) -> dict[str, object]:
    """The uniforms to set for `export_glsl(program, flavour="es300")`: name -> a float, or a
    tuple of floats for vector and array parameters (iResolution and iTime are the caller's)."""
    values = resolve(program.params, params, program.name)
    return uniform_values(_graph(program, values), values)


def export_glsl_animation(
    program,
    keyframes,
    flavour: str = "shadertoy",
    *,
    seconds_per_key: float = 1.0,
    hold: float = 1.0,
    jumps=None,
    seed: int = 0,
) -> str:
    """`program` as GLSL whose parameters move with iTime: `keyframes` is a list of parameter
    dicts (names left out take defaults), shown `seconds_per_key` apart and interpolated
    linearly in between; the last is held `hold` seconds, then it loops. `jumps[k]` (one
    collection of names per pair of consecutive keyframes) lists parameters that keep
    keyframe k's value until keyframe k + 1 instead of moving. Both flavours write every
    value in as constants; the `animate` hook is there as in `export_glsl`."""
    values = [
        resolve(program.params, kf, f"{program.name} (keyframe {k})")
        for k, kf in enumerate(keyframes)
    ]
    segments = [frozenset(names) for names in (jumps or ())]
    known = {spec.name for spec in program.params}
    unknown = sorted(set().union(*segments) - known) if segments else []
    if unknown:
        raise ParamError(f"jumps name no parameter of {program.name}: {', '.join(unknown)}")
    timeline = Keyframes(tuple(values), float(seconds_per_key), float(hold), tuple(segments))
    graph = _graph(program, values[0])
    return print_shader(graph, _layout(program), values[0], flavour, check_seed(seed), timeline)
