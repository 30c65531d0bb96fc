"""The hand-written Shadertoy-style shaders of examples/glsl/: each imports, renders on JAX as
Mesa renders the original GLSL (>= 40 dB PSNR), and fits a Pillow-drawn target (a test-sized
run: 32x32, one restart from the shader's own values, 6 iterations of plain L2; the loss
falls)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from PIL import Image, ImageDraw

import dirax as dx
from dirax.glsl import load_glsl
from dirax.optimize.images import psnr
from dirax.optimize.space import resampled
from tests.glsl.mesa import render_original

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "glsl"
NAMES = sorted(p.stem for p in EXAMPLES.glob("*.glsl"))
SIZE = (32, 32)
MIN_PSNR = 40.0


def _disc(draw, box, fill):
    draw.ellipse(box, fill=fill)


def _checker(draw):
    for i in range(4):
        for j in range(4):
            if (i + j) % 2:
                draw.rectangle((8 * i, 8 * j, 8 * i + 7, 8 * j + 7), fill=(240, 230, 200))


def _ramp(image):
    for x in range(SIZE[0]):
        t = x / SIZE[0]
        ImageDraw.Draw(image).line((x, 0, x, SIZE[1]), fill=(int(255 * t), 128, int(255 * (1 - t))))


def _heart(draw):
    draw.ellipse((6, 7, 17, 18), fill=(220, 30, 50))
    draw.ellipse((15, 7, 26, 18), fill=(220, 30, 50))
    draw.polygon([(7, 15), (25, 15), (16, 27)], fill=(220, 30, 50))


def _rings(draw):
    for r in (5, 10, 14):
        draw.ellipse((17 - r, 15 - r, 17 + r, 15 + r), outline=(120, 160, 230), width=2)


def _square(draw):
    c, h, a = (16, 16), 9, 0.3
    corners = [(-h, -h), (h, -h), (h, h), (-h, h)]
    turn = [
        (x * math.cos(a) - y * math.sin(a), x * math.sin(a) + y * math.cos(a)) for x, y in corners
    ]
    draw.polygon([(c[0] + x, c[1] + y) for x, y in turn], fill=(60, 170, 110))


BACKGROUNDS = {"heart": (255, 235, 235), "rotated_square": (240, 238, 230), "palette": (0, 0, 0)}
DRAWINGS = {
    "checker": _checker,
    "flower": lambda d: _disc(d, (7, 7, 25, 25), (250, 200, 60)),
    "heart": _heart,
    "raymarch_sphere": lambda d: _disc(d, (8, 9, 26, 27), (60, 130, 220)),
    "rings": _rings,
    "rotated_square": _square,
    "sdf_shapes": lambda d: (
        _disc(d, (4, 8, 16, 20), (230, 90, 50)),
        d.rectangle((18, 16, 27, 22), fill=(230, 90, 50)),
    ),
}


def target(name: str) -> np.ndarray:
    """A Pillow drawing of roughly what the shader shows, (H, W, 3) in [0, 1]."""
    image = Image.new("RGB", SIZE, BACKGROUNDS.get(name, (25, 30, 40)))
    if name == "palette":
        _ramp(image)
    else:
        DRAWINGS[name](ImageDraw.Draw(image))
    return np.asarray(image, np.float32) / 255.0


@pytest.fixture(scope="module")
def programs():
    return {name: load_glsl(EXAMPLES / f"{name}.glsl") for name in NAMES}


def test_there_are_eight_examples():
    assert len(NAMES) >= 8 and set(NAMES) == set(DRAWINGS) | {"palette"}


@pytest.mark.parametrize("name", NAMES)
def test_jax_render_matches_mesa_on_the_original(gl, programs, name):
    source = (EXAMPLES / f"{name}.glsl").read_text(encoding="utf-8")
    expected = render_original(gl, source, SIZE)
    got = np.asarray(resampled(programs[name], SIZE).render(*SIZE), np.float64)
    quality = psnr(np.clip(got, 0.0, 1.0), np.clip(expected, 0.0, 1.0))
    print(f"{name}: JAX vs Mesa at {SIZE[0]}x{SIZE[1]}: {quality:.1f} dB")
    assert quality >= MIN_PSNR


@pytest.mark.parametrize("name", NAMES)
def test_fit_to_a_pillow_target_lowers_the_loss(programs, name):
    program = programs[name]
    result = dx.fit(
        program,
        target(name),
        size=SIZE,
        restarts=1,
        iters=6,
        init=program.defaults,
        random_variables=False,
        prune=False,
        progress=False,
        multiscale=False,  # plain L2, the loss the recorded MSE is
        result_supersample=1,
    )
    errors = result.errors[:, 0]
    assert np.all(np.isfinite(errors))
    assert errors.min() < errors[0], errors
