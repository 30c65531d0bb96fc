"""The GLSL subset `dx.from_glsl` imports: each construct against NumPy's reading of the GLSL.

Programs render with the NumPy reference backend over a small canvas (no compile), and every
expected picture is written with NumPy from the GLSL's meaning.
"""

from __future__ import annotations

import numpy as np
import pytest

import dirax as dx
from dirax.glsl import glsl_to_python

W, H = 8, 6


def render(source: str, params=(), values=None) -> np.ndarray:
    program = dx.from_glsl(source, params=params, size=(W, H))
    return np.asarray(program.render(W, H, values, backend="numpy"), np.float64)


def coords():
    """fragCoord per pixel as Shadertoy gives it: (x + 0.5, H - y - 0.5), y up."""
    x = np.arange(W) + 0.5
    y = H - (np.arange(H) + 0.5)
    return np.meshgrid(x, y)


def image(body: str, head: str = "") -> str:
    return f"{head}\nvoid mainImage(out vec4 fragColor, in vec2 fragCoord) {{\n{body}\n}}\n"


def test_fragcoord_iresolution_and_swizzles():
    got = render(
        image("vec2 uv = fragCoord / iResolution.xy;\nfragColor = vec4(uv.yx, uv.x * 0.5, 1.0);")
    )
    fx, fy = coords()
    np.testing.assert_allclose(got, np.stack([fy / H, fx / W, fx / W * 0.5], -1), rtol=1e-6)


def test_swizzle_writes_and_compound_assignment():
    body = """vec3 c = vec3(0.0);
    c.zx = fragCoord;
    c.y += 2.0;
    c.xy *= vec2(2.0, 3.0);
    c[2] -= 1.0;
    c.b = c.b * 0.5;
    fragColor = vec4(c, 1.0);"""
    fx, fy = coords()
    expected = np.stack([2 * fy, np.full_like(fx, 6.0), (fx - 1) * 0.5], -1)
    np.testing.assert_allclose(render(image(body)), expected, rtol=1e-6)


def test_if_else_and_ternary_are_selects():
    body = """float v = 0.0;
    if (fragCoord.x < 3.0) { v = 1.0; } else if (fragCoord.y > 3.0) v = 2.0; else { v = 3.0; }
    float t = fragCoord.x > 5.0 ? -1.0 : v;
    fragColor = vec4(v, t, float(fragCoord.x < 2.0 && fragCoord.y < 2.0), 1.0);"""
    fx, fy = coords()
    v = np.where(fx < 3, 1.0, np.where(fy > 3, 2.0, 3.0))
    expected = np.stack([v, np.where(fx > 5, -1.0, v), ((fx < 2) & (fy < 2)).astype(float)], -1)
    np.testing.assert_allclose(render(image(body)), expected)


def test_functions_inout_out_and_early_return():
    head = """void bump(inout float a, out float b, float k) { a += k; b = 2.0 * a; }
float f(float x) {
    if (x < 2.0) return -x;
    if (x > 6.0) { return 10.0; }
    x *= 2.0;
    return x;
}"""
    body = """float a = fragCoord.x;
    float b;
    bump(a, b, 1.0);
    fragColor = vec4(a, b, f(fragCoord.x), 1.0);"""
    fx, _ = coords()
    f = np.where(fx < 2, -fx, np.where(fx > 6, 10.0, 2 * fx))
    np.testing.assert_allclose(render(image(body, head)), np.stack([fx + 1, 2 * (fx + 1), f], -1))


def test_loops_unroll_with_break_and_continue_masked():
    head = "#define N 6"
    body = """float s = 0.0;
    float last = -1.0;
    for (int i = 0; i < N; i++) {
        if (i == 1) continue;
        if (float(i) > fragCoord.x) break;
        s += float(i);
        last = float(i);
    }
    float t = 0.0;
    for (float k = 1.0; k <= 2.0; k += 0.5) t += k;
    fragColor = vec4(s, last, t, 1.0);"""
    fx, _ = coords()
    s, last = np.zeros_like(fx), np.full_like(fx, -1.0)
    alive = np.ones_like(fx, bool)
    for i in range(6):
        if i == 1:
            continue
        alive &= ~(i > fx)
        s = np.where(alive, s + i, s)
        last = np.where(alive, i, last)
    expected = np.stack([s, last, np.full_like(fx, 4.5)], -1)
    np.testing.assert_allclose(render(image(body, head)), expected)


def test_return_inside_a_loop():
    head = """float first(float x) {
    for (int i = 0; i < 8; i++) {
        if (float(i) * 1.5 > x) return float(i);
    }
    return -1.0;
}"""
    fx, _ = coords()
    expected = np.where(fx < 7 * 1.5, np.floor(fx / 1.5) + 1, -1.0)
    got = render(image("fragColor = vec4(vec3(first(fragCoord.x)), 1.0);", head))
    np.testing.assert_allclose(got[..., 0], expected)


def test_matrices_are_column_major():
    body = """mat2 m = mat2(1.0, 2.0, 3.0, 4.0);
    vec2 v = vec2(fragCoord.x, 1.0);
    vec2 a = m * v;
    vec2 b = v * m;
    mat2 mm = m * m;
    fragColor = vec4(a.x, b.y, mm[1][0], 1.0);"""
    fx, _ = coords()
    m = np.array([[1.0, 3.0], [2.0, 4.0]])  # rows of mat2(1, 2, 3, 4)
    a0 = m[0, 0] * fx + m[0, 1]
    b1 = fx * m[0, 1] + m[1, 1]
    expected = np.stack([a0, b1, np.full_like(fx, (m @ m)[0, 1])], -1)
    np.testing.assert_allclose(render(image(body)), expected)


def test_builtins_match_numpy():
    body = """float x = fragCoord.x / 8.0;
    vec3 a = vec3(atan(x, 0.5) + atan(x), pow(x, 1.5) + exp(x) - log(x + 1.0), sqrt(x));
    a += vec3(abs(x - 0.5) + sign(x - 0.5), floor(3.0 * x) + ceil(3.0 * x) + fract(3.0 * x),
              mod(-x, 0.3));
    a += vec3(min(x, 0.3) + max(x, 0.6), clamp(x, 0.2, 0.7) + mix(1.0, 3.0, x), step(0.5, x));
    a += vec3(smoothstep(0.2, 0.8, x), length(vec2(x, 1.0)) + distance(vec2(x), vec2(1.0)),
              dot(vec2(x, 2.0), vec2(3.0, x)));
    a += cross(vec3(x, 1.0, 0.0), vec3(0.0, 1.0, x)) + normalize(vec3(x, 1.0, 2.0))
        + reflect(vec3(x, 1.0, 0.0), vec3(0.0, 1.0, 0.0));
    fragColor = vec4(a + vec3(sin(x) * cos(x) + tan(x)), 1.0);"""
    x = coords()[0] / 8.0
    t = np.clip((x - 0.2) / 0.6, 0, 1)
    n = np.stack([x, np.ones_like(x), 2 * np.ones_like(x)], -1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    cross = np.stack([x * 1 - 0 * 1, 0 * 0 - x * x, x * 1 - 1 * 0], -1)
    reflect = np.stack([x, -np.ones_like(x), np.zeros_like(x)], -1)
    base = np.stack(
        [
            np.arctan2(x, 0.5)
            + np.arctan(x)
            + abs(x - 0.5)
            + np.sign(x - 0.5)
            + np.minimum(x, 0.3)
            + np.maximum(x, 0.6)
            + t * t * (3 - 2 * t),
            x**1.5
            + np.exp(x)
            - np.log(x + 1)
            + np.floor(3 * x)
            + np.ceil(3 * x)
            + (3 * x) % 1
            + np.clip(x, 0.2, 0.7)
            + 1
            + 2 * x
            + np.hypot(x, 1)
            + np.sqrt(2) * abs(x - 1),
            np.sqrt(x) + np.mod(-x, 0.3) + (x >= 0.5) + 3 * x + 2 * x,
        ],
        -1,
    )
    expected = base + cross + n + reflect + (np.sin(x) * np.cos(x) + np.tan(x))[..., None]
    np.testing.assert_allclose(render(image(body)), expected, rtol=2e-5, atol=2e-5)


def test_parameters_from_uniforms_annotations_and_names():
    source = """#define GAIN 2.0
const float R = 0.5;  // dirax: param 0 1
uniform vec2 shift;   // dirax: param -4 4 1
const float K = 3.0;
void mainImage(out vec4 fragColor, in vec2 fragCoord) {
    fragColor = vec4(GAIN * R + shift.x, shift.y, K, 1.0);
}"""
    program = dx.from_glsl(source, params=["K", "GAIN"], size=(W, H))
    specs = {p.name: p for p in program.params}
    assert list(specs) == ["GAIN", "R", "shift", "K"]
    assert specs["R"].lo == (0.0,) and specs["R"].hi == (1.0,) and specs["R"].default == (0.5,)
    assert specs["shift"].default == (1.0, 1.0) and specs["shift"].hi == (4.0, 4.0)
    assert specs["K"].lo == (0.0,) and specs["K"].hi == (6.0,)  # 3 +- max(|3|, 1)
    got = np.asarray(program.render(2, 2, {"R": 0.25, "shift": (3.0, -1.0)}, backend="numpy"))
    np.testing.assert_allclose(got[0, 0], [2 * 0.25 + 3, -1, 3])


def test_itime_is_a_parameter_when_read():
    source = image("fragColor = vec4(vec3(sin(iTime)), 1.0);")
    program = dx.from_glsl(source, size=(W, H))
    assert [p.name for p in program.params] == ["iTime"]
    got = np.asarray(program.render(2, 2, {"iTime": 0.5}, backend="numpy"))
    np.testing.assert_allclose(got[..., 0], np.sin(0.5), rtol=1e-6)


def test_python_output_is_one_statement_per_glsl_line():
    source = image("float d = length(fragCoord);\nfragColor = vec4(vec3(d), 1.0);", "#define N 3")
    code = glsl_to_python(source, name="demo")
    assert "N = 3  # 1: #define N 3" in code
    assert "d = dx.length(fragCoord)  # 3: float d = length(fragCoord);" in code
    assert "@dx.program(params=PARAMS, size=SIZE, name='demo')" in code
    compile(code, "demo.py", "exec")


def test_a_loop_counter_changed_in_the_loop_is_refused():
    body = "for (int i = 0; i < 3; i++) { i = 2; }\nfragColor = vec4(1.0);"
    with pytest.raises(dx.ProgramLoadError, match="3:29: the loop counter i is changed"):
        dx.from_glsl(image(body))
