"""The GLSL backend, part 2: whole shaders around the printed program.

A backend: it gets a graph, the layout size and the parameter values, and returns shader text
(`dirax.export` is the public entry point that collects those from a program). Two flavours:

* ``shadertoy``: ``mainImage(out vec4 fragColor, in vec2 fragCoord)`` over Shadertoy's
  ``iResolution`` and ``iTime``, no ``#version`` and no declarations of those (Shadertoy adds
  them); the parameters are named ``const`` values.
* ``es300``: a complete GLSL ES 3.0 fragment shader with ``uniform vec3 iResolution``,
  ``uniform float iTime`` and one uniform per parameter (`uniform_values` gives their values).

Both map the canvas onto the program's layout (pixel centres at +0.5, x right, y down, as
`Program.render`): x = fragCoord.x * W0 / iResolution.x, y = (iResolution.y - fragCoord.y) *
H0 / iResolution.y, so the picture fills the canvas at any resolution. The output becomes a
colour as `dirax render` writes it (scalar grey, vec2 RG, vec3 RGB, vec4 RGBA; alpha 1 unless
given; NaN -> 0, clamped to [0, 1]) after passing through ``animate(color, pos, t)``, an empty
function at the top that a person edits to animate the picture.

With `jitter` (n offsets in layout pixels), the shader is n-sample jittered supersampling of
the program instead: ``dx_supersampled`` loops over the offsets (the uniform array
``DX_JITTER``, which the caller sets) inside the fragment shader and
averages the program's colours before ``animate`` and the display clamp (the tuner times it
against smoothed shaders, `dirax.tune.gl`). Without it the text is as before.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from dirax.backends.glsl import Body, float_literal, print_body
from dirax.backends.glsl_keyframes import Keyframes, keyframe_parts
from dirax.errors import DiraxError
from dirax.ir.graph import Graph, ParamSpec
from dirax.ir.ops import Op

FLAVOURS = ("shadertoy", "es300")
_SWIZZLE = "xyzw"

ANIMATE = """// Edit this function to animate the picture. `color` is the program's colour (before
// it is clamped to [0, 1]), `pos` the pixel centre in layout pixels (x right, y down) and
// `t` the time in seconds (iTime). The parameters above can be read here too.
vec4 animate(vec4 color, vec2 pos, float t) {
    return color;
}"""

DISPLAY = """// the colour as `dirax render` writes it: NaN -> 0, then clamped to [0, 1]
vec4 dx_display(vec4 color) {
    return mix(clamp(color, 0.0, 1.0), vec4(0.0), isnan(color));
}"""

# What Shadertoy puts around a pasted shader (WebGL2): used to compile and render the
# Shadertoy flavour outside Shadertoy, e.g. on a local page or in the tests.
SHADERTOY_PRELUDE = """#version 300 es
precision highp float;
precision highp int;
uniform vec3 iResolution;
uniform float iTime;
uniform float iTimeDelta;
uniform int iFrame;
uniform vec4 iMouse;
uniform vec4 iDate;
"""
SHADERTOY_MAIN = """
out vec4 dx_shadertoy_out;
void main() {
    mainImage(dx_shadertoy_out, gl_FragCoord.xy);
}
"""

# A vertex shader that covers the canvas with one triangle (attribute `dx_corner`).
FULLSCREEN_VERTEX = """#version 300 es
in vec2 dx_corner;
void main() {
    gl_Position = vec4(dx_corner, 0.0, 1.0);
}
"""
FULLSCREEN_CORNERS = (-1.0, -1.0, 3.0, -1.0, -1.0, 3.0)


def wrap_shadertoy(code: str) -> str:
    """A Shadertoy-flavour export as the complete ES 3.0 fragment shader Shadertoy runs."""
    return SHADERTOY_PRELUDE + code + SHADERTOY_MAIN


@dataclass(frozen=True)
class Slot:
    """How one parameter appears in GLSL: its identifier and type."""

    spec: ParamSpec
    name: str

    @property
    def type(self) -> str:
        n = self.spec.size
        return f"vec{n}" if 2 <= n <= 4 else "float"  # longer ones are float arrays

    @property
    def array(self) -> str:
        return f"[{self.spec.size}]" if self.spec.size > 4 else ""

    def ref(self, index: int) -> str:
        n = self.spec.size
        if n == 1:
            return self.name
        return f"{self.name}.{_SWIZZLE[index]}" if n <= 4 else f"{self.name}[{index}]"

    def literal(self, value: np.ndarray) -> str:
        items = ", ".join(float_literal(v) for v in np.asarray(value, np.float64).reshape(-1))
        n = self.spec.size
        return items if n == 1 else f"vec{n}({items})" if n <= 4 else f"float[{n}]({items})"

    def uniform_value(self, value: np.ndarray) -> float | tuple[float, ...]:
        floats = tuple(float(np.float32(v)) for v in np.asarray(value).reshape(-1))
        return floats[0] if self.spec.size == 1 else floats

    def comment(self, value: np.ndarray | None = None) -> str:
        lo, hi = _bound(self.spec.lo), _bound(self.spec.hi)
        shown = ""
        if value is not None:
            items = [f"{float(v):g}" for v in np.asarray(value).reshape(-1)]
            shown = f" = {items[0]}" if self.spec.size == 1 else f" = ({', '.join(items)})"
        return f"// {comment_text(self.spec.name)}{shown}, range [{lo}, {hi}]"


def comment_text(text: str) -> str:
    """Text safe inside a `//` comment: one line of ASCII (WebGL is strict about both)."""
    return " ".join(str(text).split()).encode("ascii", "backslashreplace").decode("ascii")


def _bound(values) -> str:
    shown = [f"{float(v):g}" for v in values]
    return shown[0] if len(set(shown)) == 1 else "(" + ", ".join(shown) + ")"


def glsl_identifier(name: str) -> str:
    """A parameter name as a GLSL identifier: prefixed with `p_` (no keyword, built-in or
    reserved `gl_` name starts so), other characters than [A-Za-z0-9_] spelt as their code
    point, and no `__` (reserved in GLSL ES)."""
    spelt = "".join(
        c if c.isascii() and (c.isalnum() or c == "_") else f"u{ord(c):x}" for c in name
    )
    return re.sub("_{2,}", "_", "p_" + spelt)


def slots(graph: Graph) -> list[Slot]:
    """The parameters the graph reads (pruned components' parameters are not), with unique
    GLSL names, in declaration order."""
    used = {n.arg[0] for n in graph.nodes if n.op is Op.PARAM}
    out: list[Slot] = []
    taken: set[str] = set()
    for spec in graph.params:
        if spec.name not in used:
            continue
        name, k = glsl_identifier(spec.name), 2
        while name in taken:
            name, k = f"{glsl_identifier(spec.name)}_{k}", k + 1
        taken.add(name)
        out.append(Slot(spec, name))
    return out


def uniform_values(graph: Graph, values: dict[str, np.ndarray]) -> dict[str, object]:
    """For the es300 flavour: uniform name -> value (a float, or a tuple for vectors and
    arrays) of every parameter uniform the shader declares."""
    return {s.name: s.uniform_value(values[s.spec.name]) for s in slots(graph)}


def _channels(graph: Graph) -> int:
    n = len(graph.outputs)
    traced = graph.record.traced
    return traced.channels if traced is not None else (n if n > 1 else 0)


def _color(body: Body, channels: int) -> str:
    out = body.outputs
    if channels == 0:
        return f"vec4(vec3({out[0]}), 1.0)"
    rgba = list(out) + ["0.0"] * (3 - len(out)) + ["1.0"] * (len(out) < 4)
    text = "vec4(" + ", ".join(rgba[:4]) + ")"
    if len(text) <= 80:
        return text
    return "vec4(\n" + ",\n".join(f"        {c}" for c in rgba[:4]) + "\n    )"


def print_shader(
    graph: Graph,
    layout: tuple[int, int],
    values: dict[str, np.ndarray],
    flavour: str = "shadertoy",
    seed: int = 0,
    keyframes: Keyframes | None = None,
    jitter: np.ndarray | None = None,
) -> str:
    """The shader text of `graph` laid out over `layout` = (W0, H0) pixels. `values` maps
    every parameter to its components (written in as constants for shadertoy; uniforms'
    values for es300 come from `uniform_values`). With `keyframes`, the parameters are
    their keyframes' values instead, moving with iTime (`glsl_keyframes`), in both flavours
    written in as constants. With `jitter` ((n, 2) offsets in layout pixels), the mean of the
    program over the n offsets of every pixel centre (`supersampling_loop`; the caller sets
    the offsets into the uniform array DX_JITTER)."""
    if flavour not in FLAVOURS:
        raise DiraxError(f"unknown GLSL flavour {flavour!r}; choose one of: {', '.join(FLAVOURS)}")
    params = slots(graph)
    by_name = {s.spec.name: s for s in params}
    body = print_body(graph, lambda name, index: by_name[name].ref(index))
    w0, h0 = layout
    head = [f"// {comment_text(graph.name)}: exported by dirax ({flavour} flavour)"]
    if flavour == "shadertoy":
        head.append("// Paste into the Image tab of a new shader on shadertoy.com.")
    else:  # WebGL 2 looks for the #version line first of all
        head = ["#version 300 es", *head, "precision highp float;", "precision highp int;"]
        head += ["uniform vec3 iResolution;", "uniform float iTime;"]
    head.append(f"// layout: {w0}x{h0} pixels; x right, y down, pixel centres at +0.5")
    head.append(f"const vec2 DX_LAYOUT = vec2({float_literal(w0)}, {float_literal(h0)});")
    if body.uses_random:
        head.append(f"const highp uint DX_SEED = {int(seed)}u;  // the seed of dx.random")
    decls: list[str] = []
    timing = None
    if keyframes is not None:
        decls, timing = keyframe_parts(params, keyframes)
    for s in params if keyframes is None else ():
        if flavour == "shadertoy":
            value = s.literal(values[s.spec.name])
            decls.append(f"const {s.type} {s.name}{s.array} = {value};  {s.comment()}")
        else:
            decls.append(f"uniform {s.type} {s.name}{s.array};  {s.comment(values[s.spec.name])}")
    program = [
        "// the program, evaluated at one pixel",
        "vec4 dx_program(vec2 pos" + (", highp uvec2 index" if body.uses_random else "") + ") {",
        *[f"    {line}" for line in body.lines],
        f"    return {_color(body, _channels(graph))};",
        "}",
    ]
    index = ", uvec2(pixel)" if body.uses_random else ""
    pixel = ["    dx_keyframe(iTime);"] if timing else []
    entry = "dx_program"
    if jitter is not None:
        program += ["", supersampling_loop(len(np.reshape(jitter, (-1, 2))), body.uses_random)]
        entry = "dx_supersampled"
    pixel += [
        "    // fragCoord has y up; the program's y grows downwards",
        "    vec2 pixel = vec2(fragCoord.x, iResolution.y - fragCoord.y);",
        "    vec2 pos = pixel * (DX_LAYOUT / iResolution.xy);",
        f"    vec4 color = animate({entry}(pos{index}), pos, iTime);",
        "    fragColor = dx_display(color);",
    ]
    if flavour == "shadertoy":
        main = ["void mainImage(out vec4 fragColor, in vec2 fragCoord) {", *pixel, "}"]
    else:
        main = ["out vec4 fragColor;", "", "void main() {", "    vec2 fragCoord = gl_FragCoord.xy;"]
        main += [*pixel, "}"]
    parts = [
        "\n".join(head),
        "\n".join(decls),
        timing,
        ANIMATE,
        *body.helpers,
        DISPLAY,
        "\n".join(program),
        "\n".join(main),
    ]
    return "\n\n".join(p for p in parts if p) + "\n"


JITTER_UNIFORM = "DX_JITTER"
MAX_JITTER = 2048  # offsets a supersampling shader holds (a vec2 uniform array, 2048 vectors)


def supersampling_loop(samples: int, uses_random: bool) -> str:
    """GLSL of `dx_supersampled(pos)`: the mean of `dx_program` over `samples` offsets of the
    uniform array DX_JITTER ((n, 2) floats: layout pixels, x right, y down; the caller sets
    it), one loop in the fragment shader. A uniform, not a const array: indexing a large
    const array in a loop made Mesa's shader ~2x slower per sample and its compile minutes."""
    if not 1 <= samples <= MAX_JITTER:
        raise DiraxError(f"supersampling takes 1 to {MAX_JITTER} samples, got {samples!r}")
    index, arg = (", highp uvec2 index", ", index") if uses_random else ("", "")
    return "\n".join(
        [
            f"// {samples}-sample jittered supersampling: the program's mean over fixed offsets",
            f"uniform vec2 {JITTER_UNIFORM}[{samples}];",
            f"vec4 dx_supersampled(vec2 pos{index}) {{",
            "    vec4 total = vec4(0.0);",
            f"    for (int i = 0; i < {samples}; i++) {{",
            f"        total += dx_program(pos + {JITTER_UNIFORM}[i]{arg});",
            "    }",
            f"    return total / {float_literal(float(samples))};",
            "}",
        ]
    )
