"""Target images: every common format becomes (H, W, 3) in [0, 1]; bad files get clear errors."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from dirax.errors import ImageError
from dirax.optimize.images import (
    AspectWarning,
    default_size,
    load_target,
    psnr,
    read_image,
    save_png,
)


def test_8bit_rgb_png_round_trips(tmp_path, rng):
    pixels = rng.integers(0, 256, size=(12, 20, 3), dtype=np.uint8)
    Image.fromarray(pixels).save(tmp_path / "a.png")
    image = read_image(tmp_path / "a.png")
    assert image.shape == (12, 20, 3) and image.dtype == np.float32
    np.testing.assert_allclose(image, pixels / 255.0, atol=1e-6)


def test_16bit_grey_png_keeps_its_precision(tmp_path):
    ramp = np.linspace(0, 65535, 40, dtype=np.uint16).reshape(5, 8)
    Image.fromarray(ramp).save(tmp_path / "g16.png")
    image = read_image(tmp_path / "g16.png")
    assert image.shape == (5, 8, 3)
    np.testing.assert_allclose(image[..., 0], ramp / 65535.0, atol=1e-6)
    assert len(np.unique(image)) == 40  # not quantised to 8 bits


def test_rgba_is_composited_over_the_background(tmp_path):
    rgba = np.zeros((4, 4, 4), dtype=np.uint8)
    rgba[..., 0] = 255  # red, half transparent
    rgba[..., 3] = 128
    Image.fromarray(rgba, mode="RGBA").save(tmp_path / "a.png")
    image = read_image(tmp_path / "a.png")
    alpha = 128 / 255
    np.testing.assert_allclose(image[0, 0], [1.0, 1 - alpha, 1 - alpha], atol=1e-6)
    black = read_image(tmp_path / "a.png", background=(0, 0, 0))
    np.testing.assert_allclose(black[0, 0], [alpha, 0, 0], atol=1e-6)


def test_jpeg_and_palette_images_are_read(tmp_path):
    Image.new("RGB", (10, 6), (200, 30, 40)).save(tmp_path / "a.jpg", quality=95)
    assert read_image(tmp_path / "a.jpg").shape == (6, 10, 3)
    Image.new("P", (7, 5), 3).save(tmp_path / "p.png")
    assert read_image(tmp_path / "p.png").shape == (5, 7, 3)


def test_not_an_image_is_a_clear_error(tmp_path):
    (tmp_path / "x.png").write_text("hello")
    with pytest.raises(ImageError, match="not an image"):
        read_image(tmp_path / "x.png")
    with pytest.raises(ImageError, match="does not exist"):
        read_image(tmp_path / "missing.png")


@pytest.mark.parametrize("size", [(1, 1), (1, 30)])
def test_tiny_images_are_rejected(tmp_path, size):
    Image.new("RGB", size).save(tmp_path / "t.png")
    with pytest.raises(ImageError, match="at least 2x2"):
        read_image(tmp_path / "t.png")


def test_mismatched_aspect_warns_and_says_how_it_was_handled(tmp_path):
    Image.new("RGB", (100, 50), (10, 20, 30)).save(tmp_path / "w.png")
    with pytest.warns(AspectWarning, match="stretched"):
        image = load_target(tmp_path / "w.png", (40, 40))
    assert image.shape == (40, 40, 3)
    np.testing.assert_allclose(image[20, 20], np.array([10, 20, 30]) / 255, atol=2e-3)


def test_default_size_caps_the_width():
    assert default_size((640, 960, 3)) == (480, 320)
    assert default_size((100, 200, 3)) == (200, 100)


def test_save_png_and_psnr(tmp_path):
    image = np.full((4, 5, 3), 0.5, np.float32)
    save_png(tmp_path / "o.png", image)
    back = read_image(tmp_path / "o.png")
    assert psnr(back, image) > 45
    assert psnr(image, image) == float("inf")
