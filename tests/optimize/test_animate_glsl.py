"""A rope sequence as one GLSL shader driven by iTime: every keyframe moved to the final layout
draws the same picture; on a real GL the shader at keyframe times and half way between draws
what the GIF's frames draw; the animation holds its last keyframe and loops; a rope that
enters later stays out until its keyframe; `dirax export SEQUENCE --glsl` writes it; MP4
export; bad input. Sequences are written by hand as in test_animate (no fitting here)."""

from __future__ import annotations

import argparse
import io

import imageio.v3 as iio
import numpy as np
import pytest

import dirax as dx
from dirax.cli.export import add_parser as add_export_parsers
from dirax.errors import DiraxError, ParamError
from dirax.optimize import animate
from dirax.optimize.images import psnr
from dirax.optimize.space import resampled
from dirax.shaders import BUILTINS
from dirax.shaders.rope import make_rope
from tests.backends.test_glsl import as_displayed, fragment_source, glslang_errors, render_gl
from tests.cli.test_export import export
from tests.optimize.test_animate import BASE, GROWN, SPLIT, keyframe, write

SIZE = (64, 64)
MIN_PSNR = 35.0  # GL (float32) against JAX of the same frame; built-ins reach >= 40 dB


@pytest.fixture
def growing(tmp_path):
    """Three keyframes: one rope of 2 segments, appended to 3, then a second rope enters."""
    two = make_rope((3, 2)).defaults | GROWN
    two["rope1_p0"], two["rope1_p2"] = (60.0, 400.0), (420.0, 380.0)
    return write(
        tmp_path / "seq",
        [
            keyframe(0, (2,), BASE, {"kind": "first", "ropes": [0]}),
            keyframe(1, (3,), GROWN, {"kind": "append", "rope": 0}),
            keyframe(2, (3, 2), two, {"kind": "new_rope", "ropes": [1]}),
        ],
        size=SIZE,
    )


def frame_picture(frame, size=SIZE) -> np.ndarray:
    view = resampled(frame.program(), size)
    return as_displayed(view.render(*size, frame.params, backend="jax"))


def test_keyframes_in_the_final_layout_draw_the_same_picture(growing):
    counts, keyframes, jumps = animate.final_layout(growing)
    assert counts == (3, 2)
    final = resampled(make_rope(counts), SIZE)
    originals = [f for f in animate.interpolate(growing, frames_per_key=1)]
    assert len(originals) == len(keyframes) == 3
    for k, (frame, params) in enumerate(zip(originals, keyframes, strict=True)):
        got = as_displayed(final.render(*SIZE, params, backend="numpy"))
        want = frame_picture(frame)
        assert psnr(got[..., :3], want[..., :3]) > 45.0, k
    # the second rope waits out of the frame and jumps in at keyframe 2, nothing else jumps
    assert jumps[0] == frozenset()
    assert jumps[1] == frozenset({"rope1_p0", "rope1_p1", "rope1_p2", "rope1_c0", "rope1_c1"})
    np.testing.assert_array_equal(keyframes[1]["rope1_p1"], (-240.0, -240.0))


def test_append_and_subdivide_keep_every_keyframe(tmp_path):
    folder = write(
        tmp_path / "three",
        [
            keyframe(0, (2,), BASE, {"kind": "first", "ropes": [0]}),
            keyframe(1, (3,), GROWN, {"kind": "append", "rope": 0}),
            keyframe(2, (4,), SPLIT, {"kind": "subdivide", "rope": 0}),
        ],
    )
    counts, keyframes, jumps = animate.final_layout(folder)
    assert counts == (4,) and jumps == [frozenset(), frozenset()]
    final = resampled(make_rope(counts), SIZE)
    for frame, params in zip(animate.interpolate(folder, 1), keyframes, strict=True):
        got = as_displayed(final.render(*SIZE, params, backend="numpy"))
        assert psnr(got[..., :3], frame_picture(frame)[..., :3]) > 45.0


@pytest.mark.parametrize("flavour", ["shadertoy", "es300"])
def test_the_shader_compiles(growing, flavour, tmp_path):
    code = animate.export_sequence_glsl(growing, flavour, seconds_per_key=0.5)
    assert glslang_errors(fragment_source(code, flavour), tmp_path) is None
    assert "dx_keyframe(iTime);" in code and "const int DX_KEYS = 3;" in code
    assert "uniform vec2" not in code  # a finished animation: every value written in
    if flavour == "shadertoy":
        assert "#version" not in code and "uniform float iTime" not in code


def test_gl_draws_the_gif_frames_at_their_times(gl, growing):
    seconds = 0.5
    code = animate.export_sequence_glsl(growing, seconds_per_key=seconds, hold=1.0)
    fragment = fragment_source(code, "shadertoy")
    frames = animate.interpolate(growing, frames_per_key=2)  # keyframe, half way, keyframe, ...
    pictures = []
    for i, frame in enumerate(frames):
        got = render_gl(gl, fragment, SIZE, time=i * seconds / 2)
        want = frame_picture(frame)
        pictures.append(got)
        assert psnr(got[..., :3], want[..., :3]) >= MIN_PSNR, f"frame {i}"
    # the frames differ from each other: the picture moves
    assert psnr(pictures[0][..., :3], pictures[2][..., :3]) < 30.0
    # half way to keyframe 2, the second rope is not drawn yet; at keyframe 2 it is
    no_rope1 = frame_picture(animate.Frame((3, 2), frames[3].params, hidden=(1,)))
    assert psnr(pictures[3][..., :3], no_rope1[..., :3]) >= MIN_PSNR
    assert psnr(pictures[4][..., :3], no_rope1[..., :3]) < 30.0
    # the last keyframe is held for `hold` seconds, then the loop starts again
    end, period = 2 * seconds, 2 * seconds + 1.0
    held = render_gl(gl, fragment, SIZE, time=end + 0.9)
    np.testing.assert_allclose(held, pictures[4], atol=1e-6)
    again = render_gl(gl, fragment, SIZE, time=period + seconds / 2)
    np.testing.assert_allclose(again, pictures[1], atol=1e-3)


def test_export_command_writes_the_animated_shader(growing, tmp_path):
    target = tmp_path / "knot.glsl"
    text = export(growing, "--glsl", "-o", target)
    assert f"wrote {target}" in text and "3 keyframes" in text
    assert "const float DX_SECONDS_PER_KEY = 1.0;" in target.read_text()
    export(growing, "--glsl", "-o", target, "--seconds-per-key", "0.25", "--flavour", "es300")
    assert "const float DX_SECONDS_PER_KEY = 0.25;" in target.read_text()
    parser = argparse.ArgumentParser(prog="dirax")
    add_export_parsers(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["export", str(growing), "--glsl", "-o", str(target), "--hold", "-1"])
    with pytest.raises(DiraxError, match="hold must be >= 0"):
        args.run(args, io.StringIO())
    assert "DX_SECONDS_PER_KEY = 0.25" in target.read_text()  # the old output is untouched


@pytest.mark.filterwarnings(r"ignore:os.fork\(\) was called:RuntimeWarning")  # ffmpeg
def test_mp4_has_every_frame(growing, tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    path = animate.write_gif(growing, tmp_path / "knot.mp4", fps=10, frames_per_key=3)
    frames = iio.imread(path)
    assert frames.shape == (2 * 3 + 1, SIZE[1], SIZE[0], 3)
    expected = animate.render_frames(animate.interpolate(growing, 3), SIZE)
    # lossy video: the frames are close to the rendered ones, in order
    for got, want in zip(frames, expected, strict=True):
        assert psnr(got / 255.0, want / 255.0) > 25.0


def test_bad_animations_fail_cleanly(growing, tmp_path):
    one = write(tmp_path / "one", [keyframe(0, (2,), BASE, {"kind": "first", "ropes": [0]})])
    with pytest.raises(DiraxError, match="one keyframe"):
        animate.export_sequence_glsl(one)
    with pytest.raises(DiraxError, match="hold must be >= 0"):
        animate.export_sequence_glsl(growing, hold=-1.0)
    circle = BUILTINS["circle"]
    with pytest.raises(DiraxError, match="2 or more keyframes"):
        dx.export_glsl_animation(circle, [{"r": 40.0}])
    with pytest.raises(ParamError, match="jumps name no parameter of circle: radius"):
        dx.export_glsl_animation(circle, [{}, {}], jumps=[{"radius"}])
    with pytest.raises(DiraxError, match="jumps lists the names per segment"):
        dx.export_glsl_animation(circle, [{}, {}, {}], jumps=[set()])
    with pytest.raises(ParamError, match="keyframe 1"):
        dx.export_glsl_animation(circle, [{}, {"nope": 1.0}])
