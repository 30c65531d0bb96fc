"""The GL timing harness (`dirax.tune.gl`): shaders timed on a headless GL context, the
supersampling loop inside the fragment shader against NumPy, and which timer the tuner picks."""

from __future__ import annotations

import math

import numpy as np
import pytest

import dirax as dx
from dirax.backends.glsl_shader import print_shader
from dirax.compile import compile_graph
from dirax.tune import gl as G
from dirax.tune.evaluate import Evaluator
from dirax.tune.variants import Gene, Space, TuneError
from tests.tune.programs import tiny

SIZE = (24, 16)


@dx.program()
def wave(x, y, p):
    edge = dx.select(x > 11.3, 1.0, 0.4)
    return (0.5 + 0.4 * dx.sin(0.7 * x + 0.45 * y)) * edge


def wave_numpy(x, y):
    return (0.5 + 0.4 * np.sin(0.7 * x + 0.45 * y)) * np.where(x > 11.3, 1.0, 0.4)


@pytest.fixture(scope="module")
def timer(gl):  # the `gl` fixture skips, saying what to install, where EGL is missing
    return G.GLTimer(SIZE, {}, sigma=0.5, min_seconds=0.02)


def test_gl_timer_returns_positive_finite_seconds(timer):
    graph = compile_graph(wave)
    plain = timer.seconds(graph, keep=True)
    looped = timer.seconds(graph, samples=8)
    assert math.isfinite(plain) and plain > 0
    assert math.isfinite(looped) and looped > 0


@pytest.mark.parametrize("n", [1, 8])
def test_supersampling_shader_renders_the_mean_of_n_jittered_samples(timer, n):
    image = timer.render(compile_graph(wave), samples=n)[..., 0]
    offsets = G.jitter_pattern(0.5, n).astype(np.float64)
    ys, xs = np.mgrid[0 : SIZE[1], 0 : SIZE[0]] + 0.5
    want = np.mean([wave_numpy(xs + dx_, ys + dy) for dx_, dy in offsets], axis=0)
    np.testing.assert_allclose(image, want, atol=2e-4)
    if n > 1:  # and it is not the one-sample picture
        assert np.abs(image - wave_numpy(xs, ys)).max() > 0.01


def test_exports_without_jitter_are_unchanged():
    graph = compile_graph(wave)
    plain = print_shader(graph, SIZE, {}, "es300")
    assert "dx_supersampled" not in plain and "DX_JITTER" not in plain
    looped = print_shader(graph, SIZE, {}, "es300", jitter=G.jitter_pattern(0.5, 4))
    assert "uniform vec2 DX_JITTER[4];" in looped and "dx_supersampled(pos)" in looped


def test_auto_picks_gl_when_there_is_a_context_else_jax(gl, monkeypatch):
    assert G.harness_for("auto") == "gl"
    assert G.harness_for("jax") == "jax"
    with pytest.raises(TuneError, match="unknown timer 'opengl'"):
        G.harness_for("opengl")
    monkeypatch.setattr(G, "_context_or_error", lambda: (None, "no EGL here"))
    assert G.harness_for("auto") == "jax"
    with pytest.raises(TuneError, match="no EGL here.*--timer jax"):
        G.harness_for("gl")


def test_the_cli_timer_flag_takes_auto_gl_or_jax(capsys):
    from dirax.cli.main import main

    assert main(["smooth", "tiny.py", "--timer", "opengl"]) == 2
    assert "invalid choice: 'opengl'" in capsys.readouterr().err


def test_gl_evaluator_times_on_gl_and_reads_errors_like_jax(gl):
    space = Space.of(tiny)
    ev = Evaluator(tiny, space, SIZE, points=40, truth_samples=200, gl_min_seconds=0.02)
    assert ev.harness == "gl"
    # the GL harness reads errors from the NumPy reference: the values JAX gives
    jax_values = ev._evaluator(ev.base_fn)(ev.points)
    np.testing.assert_allclose(ev._numpy_values(ev.graph), jax_values, atol=1e-5)
    score = ev.score(space.uniform(Gene("gaussian")))
    assert score.ok and score.seconds > 0 and math.isfinite(score.time)
    assert 0 < score.error < 1  # it smooths: less error than no AA
    ss = ev.supersampling((2,))
    assert ss[0]["n"] == 2 and ss[0]["seconds"] > 0
