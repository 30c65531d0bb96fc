"""The GLSL backend against a real GL: every built-in compiles (glslangValidator) and renders
headless (moderngl on EGL, e.g. Mesa llvmpipe) like the JAX render; each op against the NumPy
reference; the printer's tables, literals, names, the animate hook and the errors.

The GL tests skip, saying what to install, where glslangValidator or an EGL context is missing.
"""

from __future__ import annotations

import math
import shutil
import subprocess

import numpy as np
import pytest

import dirax as dx
from dirax.backends.glsl import (
    CODE_FOR_OP,
    INF,
    LEAVES,
    NAN,
    UNSUPPORTED,
    float_literal,
    print_body,
)
from dirax.backends.glsl_shader import (
    FULLSCREEN_CORNERS,
    FULLSCREEN_VERTEX,
    glsl_identifier,
    print_shader,
    wrap_shadertoy,
)
from dirax.dsl.values import unary
from dirax.errors import DiraxError, UnsupportedOpError
from dirax.export import export_glsl, glsl_uniforms
from dirax.ir.ops import Op
from dirax.optimize.images import psnr
from dirax.optimize.space import resampled
from dirax.shaders import BUILTINS, default_size

FLAVOURS = ("shadertoy", "es300")
INSTALL = "apt-get install glslang-tools libegl1 libegl-mesa0 libgl1-mesa-dri"
MIN_PSNR = 40.0


# --- real GL: glslangValidator and a headless moderngl context ----------------------------------


def fragment_source(code: str, flavour: str) -> str:
    """The complete ES 3.0 fragment shader a flavour's export runs as."""
    return wrap_shadertoy(code) if flavour == "shadertoy" else code


def glslang_errors(source: str, tmp_path) -> str | None:
    """None when glslangValidator accepts `source` as a fragment shader, else its report."""
    tool = shutil.which("glslangValidator")
    if tool is None:
        pytest.skip(f"glslangValidator not installed: {INSTALL}")
    path = tmp_path / "shader.frag"
    path.write_text(source, encoding="utf-8")
    done = subprocess.run([tool, "-S", "frag", str(path)], capture_output=True, text=True)
    return None if done.returncode == 0 else done.stdout + done.stderr


def render_gl(ctx, fragment: str, size, uniforms=None, time: float = 0.0) -> np.ndarray:
    """Draw `fragment` over a (width, height) float framebuffer: (H, W, 4), row 0 at the top."""
    import moderngl

    w, h = size
    program = ctx.program(vertex_shader=FULLSCREEN_VERTEX, fragment_shader=fragment)
    values = {"iResolution": (float(w), float(h), 1.0), "iTime": float(time), **(uniforms or {})}
    for name, value in values.items():
        if name in program:  # the GL drops uniforms the shader never reads
            program[name].value = value
    corners = ctx.buffer(np.asarray(FULLSCREEN_CORNERS, dtype="f4").tobytes())
    vao = ctx.vertex_array(program, [(corners, "2f", "dx_corner")])
    texture = ctx.texture((w, h), 4, dtype="f4")
    fbo = ctx.framebuffer(color_attachments=[texture])
    fbo.use()
    fbo.clear(0.0, 0.0, 0.0, 0.0)
    vao.render(moderngl.TRIANGLES)
    pixels = np.frombuffer(fbo.read(components=4, dtype="f4"), dtype="f4").reshape(h, w, 4)
    for thing in (fbo, texture, vao, corners, program):
        thing.release()
    return pixels[::-1].copy()  # GL's first row is the bottom one


def render_export(ctx, program, size, params=None, flavour="es300", time=0.0, edit=None):
    code = export_glsl(program, params, flavour)
    if edit is not None:
        code = edit(code)
    uniforms = glsl_uniforms(program, params) if flavour == "es300" else {}
    return render_gl(ctx, fragment_source(code, flavour), size, uniforms, time)


def as_displayed(image: np.ndarray) -> np.ndarray:
    """A JAX/NumPy render as the exported shader shows it: RGBA, NaN -> 0, clamped."""
    image = np.asarray(image, np.float64)
    if image.ndim == 2:
        image = np.repeat(image[..., None], 3, axis=-1)
    if image.shape[-1] == 2:
        image = np.concatenate([image, np.zeros_like(image[..., :1])], axis=-1)
    if image.shape[-1] == 3:
        image = np.concatenate([image, np.ones_like(image[..., :1])], axis=-1)
    return np.clip(np.nan_to_num(image, nan=0.0, posinf=1.0, neginf=0.0), 0.0, 1.0)


def canvas_size(program) -> tuple[int, int]:
    """The layout size divided by the smallest common divisor that brings it to <= 256."""
    w0, h0 = default_size(program)
    g = math.gcd(w0, h0)
    d = next((d for d in range(1, g + 1) if g % d == 0 and max(w0, h0) // d <= 256), 1)
    return w0 // d, h0 // d


def reference(program, size, params=None, backend="jax") -> np.ndarray:
    """The program over its own layout drawn at `size` (as the shader does), displayed."""
    view = resampled(program, size)
    return as_displayed(view.render(*size, params, backend=backend))


# --- every built-in: compiles, renders like JAX -------------------------------------------------


@pytest.mark.parametrize("flavour", FLAVOURS)
@pytest.mark.parametrize("name", sorted(BUILTINS))
def test_builtin_export_compiles_with_glslang(name, flavour, tmp_path):
    code = export_glsl(BUILTINS[name], flavour=flavour)
    if flavour == "shadertoy":  # Shadertoy adds these itself; declaring them is an error there
        assert "#version" not in code and "uniform" not in code
        assert "void mainImage(out vec4 fragColor, in vec2 fragCoord)" in code
    else:
        assert code.startswith("#version 300 es\n") and "void main()" in code
    assert "vec4 animate(vec4 color, vec2 pos, float t)" in code
    errors = glslang_errors(fragment_source(code, flavour), tmp_path)
    assert errors is None, errors


@pytest.mark.filterwarnings("ignore::dirax.NonFiniteWarning")
@pytest.mark.parametrize("name", sorted(BUILTINS))
def test_builtin_renders_like_jax_on_real_gl(gl, name):
    program = BUILTINS[name]
    size = canvas_size(program)
    expected = reference(program, size)
    for flavour in FLAVOURS:
        got = render_export(gl, program, size, flavour=flavour)
        quality = psnr(got, expected)
        print(f"GLSL/{flavour} vs JAX, {name} at {size[0]}x{size[1]}: PSNR {quality:.1f} dB")
        assert quality >= MIN_PSNR, f"{name} ({flavour}): PSNR {quality:.1f} dB"


def test_full_layout_size_matches_render(gl):
    program = BUILTINS["circle"]
    params = {"cx": 100.3, "cy": 141.7, "r": 60.2, "color": (0.2, 0.9, 0.4)}
    got = render_export(gl, program, (256, 256), params, "shadertoy")
    expected = as_displayed(program.render(256, 256, params))
    assert psnr(got, expected) >= 60.0


@pytest.mark.parametrize("size", [(128, 64), (300, 200)])
def test_picture_fills_any_canvas(gl, size):
    """Other aspect ratios and non-integer scales still show the whole layout."""
    program = BUILTINS["ring"]
    got = render_export(gl, program, size, flavour="shadertoy")
    assert psnr(got, reference(program, size)) >= MIN_PSNR


def test_fitted_params_and_pruned_components(gl):
    program = BUILTINS["olympic_rings_5"]
    pruned = program.without(["ring1", "ring3"])
    params = {"ring0_center": (300.0, 260.0), "ring4_radius": 120.0}
    code = export_glsl(pruned, params)
    assert "p_ring1_" not in code and "p_ring3_" not in code and "p_ring2_center" in code
    assert "const vec2 p_ring0_center = vec2(300.0, 260.0);" in code
    size = canvas_size(program)
    for flavour in FLAVOURS:
        got = render_export(gl, pruned, size, params, flavour)
        assert psnr(got, reference(pruned, size, params)) >= MIN_PSNR


def test_animate_hook_and_time(gl):
    program = BUILTINS["circle"]
    size = (64, 64)
    expected = reference(program, size)

    def edit(code):  # what a person would type into the hook
        return code.replace(
            "    return color;\n", "    return vec4(color.rgb * t, 1.0) + vec4(pos.x / 256.0);\n"
        )

    got = render_export(gl, program, size, flavour="shadertoy", time=0.5, edit=edit)
    x = (np.arange(size[0]) + 0.5) * 4.0 / 256.0
    want = np.clip(expected[..., :3] * 0.5 + x[None, :, None], 0.0, 1.0)
    np.testing.assert_allclose(got[..., :3], want, atol=2e-6)


# --- op by op against the NumPy reference --------------------------------------------------------


def _u(x):
    return (x - 8.0) * 0.37


def _v(y):
    return (y - 8.0) * 0.29


# op -> a scalar function of (u, v) in about [-3, 3] that uses it; outputs are value * 0.02 + 0.5
OP_CASES = {
    Op.NEG: lambda u, v: -u,
    Op.ADD: lambda u, v: u + v,
    Op.SUB: lambda u, v: u - v,
    Op.MUL: lambda u, v: u * v,
    Op.DIV: lambda u, v: u / v,
    Op.POW: lambda u, v: dx.pow(dx.abs(u) + 0.1, v) + dx.pow(u, 3.0) * 0.3 + dx.pow(u, 2.0),
    Op.SQRT: lambda u, v: dx.sqrt(dx.abs(u)),
    Op.EXP: lambda u, v: dx.exp(v),
    Op.LOG: lambda u, v: dx.log(dx.abs(u) + 0.01),
    Op.SIN: lambda u, v: dx.sin(u * 5.0),
    Op.COS: lambda u, v: dx.cos(v * 5.0),
    Op.TAN: lambda u, v: dx.tan(u * 0.4),
    Op.ATAN2: lambda u, v: dx.atan2(v, u),
    Op.ERF: lambda u, v: unary(Op.ERF, u),  # no DSL function: the smoothing transform emits it
    Op.MIN: lambda u, v: dx.min(u, v),
    Op.MAX: lambda u, v: dx.max(u, v),
    Op.ABS: lambda u, v: dx.abs(u),
    Op.LT: lambda u, v: dx.select(u < v, 1.0, -1.0),
    Op.LE: lambda u, v: dx.select(dx.floor(u) <= dx.floor(v), 1.0, -1.0),
    Op.GT: lambda u, v: dx.select(u > v, 1.0, -1.0),
    Op.GE: lambda u, v: dx.select(dx.floor(u) >= dx.floor(v), 1.0, -1.0),
    Op.EQ: lambda u, v: dx.select(dx.floor(u) == dx.floor(v), 1.0, -1.0),
    Op.NE: lambda u, v: dx.select(dx.floor(u) != dx.floor(v), 1.0, -1.0),
    Op.AND: lambda u, v: dx.select((u > 0.0) & (v > 0.0), 1.0, -1.0),
    Op.OR: lambda u, v: dx.select((u > 0.0) | (v > 0.0), 1.0, -1.0),
    Op.NOT: lambda u, v: dx.select(~(u > v), 1.0, -1.0),
    Op.SELECT: lambda u, v: dx.select(u > v, u, v * 2.0),
    Op.FLOOR: lambda u, v: dx.floor(u * 1.7),
    Op.FRACT: lambda u, v: dx.fract(u * 1.7),
    Op.MOD: lambda u, v: dx.mod(u * 3.0, v),
    Op.SIGN: lambda u, v: dx.sign(u),
}


def test_every_op_has_a_rule_or_a_reason():
    rules, leaves, unsupported = set(CODE_FOR_OP), set(LEAVES), set(UNSUPPORTED)
    assert rules | leaves | unsupported == set(Op)
    assert not (rules & leaves) and not (rules & unsupported) and not (leaves & unsupported)
    assert set(OP_CASES) == rules


@pytest.mark.parametrize("op", sorted(OP_CASES, key=lambda op: op.name), ids=lambda op: op.name)
def test_op_matches_numpy_reference_on_gl(gl, op):
    case = OP_CASES[op]

    @dx.program(axes=("x", "y"), name=f"op_{op.name.lower()}")
    def sweep(x, y, p):
        return case(_u(x), _v(y)) * 0.02 + 0.5

    sweep.default_size = (16, 16)
    assert sweep.graph.count(op) >= 1
    got = render_export(gl, sweep, (16, 16))
    want = as_displayed(sweep.render(16, 16, backend="numpy"))
    assert np.all((want[..., 0] > 0.0) & (want[..., 0] < 1.0))  # nothing clamped
    np.testing.assert_allclose(got, want, atol=3e-6)


@pytest.mark.filterwarnings("ignore::dirax.NonFiniteWarning")
@pytest.mark.parametrize(
    "a, b",
    [(-2.0, 3.0), (-2.0, 2.0), (-2.0, 0.5), (0.0, 0.0), (0.0, 2.0), (0.0, -1.0), (-0.0, 0.0)],
)
def test_special_values_follow_numpy(gl, a, b):
    """Where GLSL's built-ins are undefined (pow of negative bases, 0 ** 0, atan2(0, 0), sqrt
    and log below 0), the export follows the NumPy definition."""

    @dx.program(params={"a": dx.param(a), "b": dx.param(b)}, axes=("x", "y"))
    def special(x, y, p):
        channels = (
            dx.pow(p.a, p.b) * 0.05 + 0.5,
            dx.atan2(p.b, p.a) * 0.1 + 0.5,
            dx.sqrt(p.a + 0.5) * 0.5,
            dx.log(p.b + 1.0) * 0.1 + 0.5,
        )
        return dx.vec4(*channels)

    special.default_size = (2, 2)
    got = render_export(gl, special, (2, 2), {"a": a, "b": b})
    want = as_displayed(special.render(2, 2, {"a": a, "b": b}, backend="numpy"))
    np.testing.assert_allclose(got, want, atol=3e-6)


def test_random_is_the_same_hash(gl):
    @dx.program(axes=("x", "y"))
    def noise(x, y, p):
        r = dx.random()
        return dx.vec3(r, dx.random(5), r * 0.5)

    noise.default_size = (40, 24)
    code = export_glsl(noise, flavour="es300", seed=7)
    got = render_gl(gl, code, (40, 24))
    want = as_displayed(noise.render(40, 24, seed=7, backend="numpy"))
    np.testing.assert_array_equal(got, want)


def test_bool_output_scalar_output_and_long_vector_params(gl, tmp_path):
    @dx.program(params={"w": dx.param(tuple(0.1 * i for i in range(6)))}, axes=("x", "y"))
    def mixed(x, y, p):
        total = sum(p.w[i] for i in range(6))
        return dx.select(x < 8.0, (x + y) * 0.01 * total, (y < 5.0) * 1.0)

    mixed.default_size = (16, 16)
    params = {"w": [0.3, 0.1, 0.0, 0.2, 0.4, 0.1]}
    code = export_glsl(mixed, params)
    assert "const float p_w[6] = float[6](0.3, 0.1, 0.0, 0.2, 0.4, 0.1);" in code
    assert glsl_uniforms(mixed, params) == {"p_w": tuple(float(np.float32(v)) for v in params["w"])}
    for flavour in FLAVOURS:
        errors = glslang_errors(
            fragment_source(export_glsl(mixed, params, flavour), flavour), tmp_path
        )
        assert errors is None, errors
        got = render_export(gl, mixed, (16, 16), params, flavour)
        want = as_displayed(mixed.render(16, 16, params, backend="numpy"))
        np.testing.assert_allclose(got, want, atol=3e-6)

    @dx.program(axes=("x", "y"))
    def edge(x, y, p):
        return x < 5.0

    edge.default_size = (8, 8)
    got = render_export(gl, edge, (8, 8), flavour="shadertoy")
    np.testing.assert_array_equal(got, as_displayed(edge.render(8, 8, backend="numpy")))

    @dx.program(axes=("x", "y"))
    def two(x, y, p):
        return dx.vec2(x * 0.1, dx.select(y < 3.0, 0.25, 0.75))

    two.default_size = (8, 8)
    got = render_export(gl, two, (8, 8), flavour="shadertoy")
    assert np.all(got[..., 2] == 0.0) and np.all(got[..., 3] == 1.0)
    np.testing.assert_allclose(got, as_displayed(two.render(8, 8, backend="numpy")), atol=3e-7)


def test_long_single_use_chains_are_cut_by_variables(gl):
    @dx.program(axes=("x", "y"))
    def chain(x, y, p):
        v = x * 0.01
        for _ in range(100):
            v = dx.sin(v) * 0.99 + 0.001
        return v

    chain.default_size = (8, 8)
    body = print_body(chain.graph, lambda name, i: name)
    assert 4 <= len(body.lines) <= 12
    assert max(len(line) for line in [*body.lines, *body.outputs]) < 1200
    got = render_export(gl, chain, (8, 8))
    np.testing.assert_allclose(got, as_displayed(chain.render(8, 8, backend="numpy")), atol=1e-5)


# --- the printer without a GL --------------------------------------------------------------------


def test_float_literals_are_glsl_es_floats():
    assert float_literal(1) == "1.0"
    assert float_literal(0.1) == "0.1"
    assert float_literal(128.0) == "128.0"
    assert float_literal(1e9) == "1e+09"
    assert float_literal(-2.5) == "(-2.5)"
    assert float_literal(-0.0) == "(-0.0)"
    assert float_literal(math.inf) == INF
    assert float_literal(-math.inf) == f"(-{INF})"
    assert float_literal(1e39) == INF  # beyond float32
    assert float_literal(math.nan) == NAN
    for value in (0.1, 1 / 3, 3.4e38, 1e-30, 123456.789):
        text = float_literal(value)
        assert np.float32(text) == np.float32(value)


def test_shared_nodes_get_one_variable_single_use_nodes_are_inlined():
    program = BUILTINS["circle"]
    body = print_body(program.graph, lambda name, i: f"{name}[{i}]")
    declared = [line.split(" = ")[0] for line in body.lines]
    # dx = x - cx and dy = y - cy are read twice (squared), the test dist < r by each channel
    assert [d.split()[0] for d in declared] == ["float", "float", "bool"]
    assert len(body.outputs) == 3 and all("?" in out for out in body.outputs)


def test_template_operands_used_twice_count_as_shared():
    @dx.program(axes=("x", "y"))
    def f(x, y, p):
        return dx.fract(x * 0.3)

    body = print_body(f.graph, lambda name, i: name)
    assert len(body.lines) == 1 and body.outputs[0].count(body.lines[0].split()[1]) == 2


def test_parameter_names_become_valid_identifiers(tmp_path):
    assert glsl_identifier("r") == "p_r"
    assert glsl_identifier("gl_x") == "p_gl_x"
    assert glsl_identifier("a__b") == "p_a_b"
    assert glsl_identifier("θ") == "p_u3b8"

    @dx.program(
        params={
            "gl_x": dx.param(1.0),
            "a__b": dx.param(2.0),
            "a_b": dx.param(3.0),
            "θ": dx.param(4.0),
        },
        axes=("x", "y"),
    )
    def named(x, y, p):
        return (x * p.gl_x + p.a__b + p.a_b + p.θ) * 0.001

    code = export_glsl(named)
    for declared in ("p_gl_x", "p_a_b", "p_a_b_2", "p_u3b8"):
        assert f"const float {declared} = " in code
    assert glslang_errors(wrap_shadertoy(code), tmp_path) is None


def test_unsupported_ops_are_reported_together():
    graph = dx.compile_graph(BUILTINS["circle"], "adelta")  # cotangent inputs, neighbour reads
    with pytest.raises(UnsupportedOpError) as info:
        print_shader(graph, (256, 256), {})
    message = str(info.value)
    assert "2 op(s)" in message and "circle.adelta" in message
    assert "input (3 nodes)" in message and "neighbor (" in message


def test_programs_over_other_axes_and_unknown_flavours_fail_clearly():
    @dx.program(axes=("t",))
    def tone(t, p):
        return dx.sin(t * 0.1)

    with pytest.raises(UnsupportedOpError, match="two axes"):
        export_glsl(tone)
    with pytest.raises(DiraxError, match="shadertoy, es300"):
        export_glsl(BUILTINS["circle"], flavour="webgpu")
    with pytest.raises(dx.ParamError, match="no parameter 'radius'"):
        export_glsl(BUILTINS["circle"], {"radius": 3.0})
