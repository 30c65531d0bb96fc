"""The DSL: operator sugar, numbers mixing with traced values, vectors, helpers, tracing errors."""

from __future__ import annotations

import numpy as np
import pytest

import dirax as dx
from dirax.ir import Op

W, H = 7, 5
X = np.arange(W) + 0.5
Y = (np.arange(H) + 0.5)[:, None]


def render(fn, params=None, **decl):
    prog = dx.program(params=decl or None)(fn)
    return prog.render(W, H, params, backend="numpy", dtype=np.float64), prog


def test_arithmetic_sugar_and_numpy_scalars():
    img, _ = render(lambda x, y, p: (x - 1) * np.float32(2) / (y + 1) + 3 % (x + 1) - -(x**2))
    want = (X - 1) * 2 / (Y + 1) + np.mod(3, X + 1) + X**2
    np.testing.assert_allclose(img, want, rtol=1e-12)


def test_powers_with_constant_exponents():
    img, prog = render(lambda x, y, p: x**2 + x**0.5 + x**-1 + x**3 + x**0 + x**1)
    np.testing.assert_allclose(img, X**2 + np.sqrt(X) + 1 / X + X**3 + 1 + X + 0 * Y, rtol=1e-12)
    ops = {n.op for n in prog.graph.nodes}
    assert Op.SQRT in ops and Op.POW in ops  # x**3 stays pow; x**2 is a product


def test_comparisons_logic_and_select():
    def fn(x, y, p):
        inside = (x > 2) & (y <= 3) | ~(x < 6)
        return dx.select(inside, x, -y) + dx.select(x == 3.5, 100.0, 0.0)

    img, _ = render(fn)
    inside = ((X > 2) & (Y <= 3)) | ~(X < 6)
    np.testing.assert_allclose(img, np.where(inside, X, -Y) + np.where(X == 3.5, 100, 0))


def test_bools_used_as_numbers_are_zero_or_one():
    img, _ = render(lambda x, y, p: (x > 3) * 2.0 + (y > 2))
    np.testing.assert_allclose(img, (X > 3) * 2.0 + (Y > 2))


def test_math_functions_match_numpy():
    def fn(x, y, p):
        a = dx.sin(x) + dx.cos(y) + dx.tan(x * 0.1) + dx.exp(-x) + dx.log(y) + dx.sqrt(x)
        b = dx.atan2(y - 2, x - 3) + dx.pow(x, y * 0.2) + dx.floor(x * 0.7) + dx.fract(x * 0.7)
        c = dx.mod(x - 3, 2.0) + dx.sign(x - 3.5) + dx.abs(x - 3) + dx.min(x, y) + dx.max(x, y)
        d = dx.clamp(x, 2, 4) + dx.step(3.0, x) + dx.mix(x, y, 0.25) + dx.smoothstep(1, 6, x)
        return a + b + c + d

    img, _ = render(fn)
    t = np.clip((X - 1) / 5, 0, 1)
    want = (
        np.sin(X)
        + np.cos(Y)
        + np.tan(X * 0.1)
        + np.exp(-X)
        + np.log(Y)
        + np.sqrt(X)
        + np.arctan2(Y - 2, X - 3)
        + X ** (Y * 0.2)
        + np.floor(X * 0.7)
        + (X * 0.7) % 1
        + (X - 3) % 2
        + np.sign(X - 3.5)
        + np.abs(X - 3)
        + np.minimum(X, Y)
        + np.maximum(X, Y)
        + np.clip(X, 2, 4)
        + (X >= 3)
        + X
        + (Y - X) * 0.25
        + t * t * (3 - 2 * t)
    )
    np.testing.assert_allclose(img, want, rtol=1e-12)


def test_vectors_swizzles_and_helpers():
    def fn(x, y, p):
        v = dx.vec3(x, y, 1.0)
        n = dx.normalize(v)
        c = dx.cross(v, dx.vec3(0.0, 0.0, 1.0))
        return dx.vec4(dx.dot(v, v), dx.length(v.xy), n.z + c.x, v.zyx.r * 2 + v.g)

    img, prog = render(fn)
    assert img.shape == (H, W, 4) and prog.output_size == 4
    r = np.sqrt(X**2 + Y**2 + 1)
    np.testing.assert_allclose(img[..., 0], X**2 + Y**2 + 1)
    np.testing.assert_allclose(img[..., 1], np.sqrt(X**2 + Y**2 + 0 * X))
    np.testing.assert_allclose(img[..., 2], 1 / r + Y)
    np.testing.assert_allclose(img[..., 3], 2 + Y + 0 * X)


def test_vector_parameters_and_python_loops_unroll():
    def fn(x, y, p):
        total = 0.0
        for k in range(4):  # unrolled at trace time
            total = total + dx.select(x > k, p.w.x * k, p.w.y)
        return dx.vec3(total, p.w.x, p.many[5])

    img, prog = render(fn, w=dx.param((2.0, -1.0)), many=dx.param(tuple(range(8))))
    want = sum(np.where(k < X, 2.0 * k, -1.0) for k in range(4))
    np.testing.assert_allclose(img[..., 0], want + 0 * Y)
    assert img[0, 0, 2] == 5.0
    assert prog.graph.count(Op.SELECT) == 4  # one per iteration, shared comparisons


def test_constant_and_one_dimensional_programs():
    img, _ = render(lambda x, y, p: 0.25)
    assert img.shape == (H, W) and (img == 0.25).all()

    @dx.program(params={"f": dx.param(3.0)}, axes=("t",))
    def tone(t, p):
        return dx.sin(t * p.f * 0.01)

    wave = tone.render(shape=(100,), backend="numpy", dtype=np.float64)
    np.testing.assert_allclose(wave, np.sin((np.arange(100) + 0.5) * 0.03))


def test_random_streams_are_distinct_and_seeded():
    prog = dx.program()(lambda x, y, p: dx.vec2(dx.random(), dx.random()))
    a = prog.render(32, 32, seed=1)
    assert not np.array_equal(a[..., 0], a[..., 1])
    np.testing.assert_array_equal(a, prog.render(32, 32, seed=1))
    assert not np.array_equal(a, prog.render(32, 32, seed=2))


def test_python_if_on_a_traced_value_names_the_user_line():
    def branchy(x, y, p):
        if x > 3:  # the offending line
            return x
        return y

    prog = dx.program()(branchy)
    with pytest.raises(dx.TraceError) as err:
        prog.render(W, H)
    message = str(err.value)
    assert "test_values.py" in message and "if x > 3" in message and "dx.select" in message


def test_traced_exponent_and_foreign_objects_are_rejected():
    with pytest.raises(dx.TraceError, match="dx.pow"):
        render(lambda x, y, p: 2.0**x)
    with pytest.raises(dx.TraceError, match="returned str"):
        render(lambda x, y, p: "red")
    with pytest.raises(dx.TraceError, match="sizes differ"):
        render(lambda x, y, p: dx.vec3(x) + dx.vec2(y))
    with pytest.raises(dx.TraceError, match="only be used inside"):
        dx.random()


def test_user_exceptions_while_tracing_point_at_their_line():
    def broken(x, y, p):
        return x + [1, 2][5]

    with pytest.raises(dx.TraceError, match=r"test_values.py:\d+.*IndexError"):
        _ = dx.program()(broken).graph
