"""The target images and their drawing scripts: documented sizes, reproducible, Pillow only,
and close to (but not the same as) what their shaders draw at the defaults."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from dirax.shaders.olympic_rings import olympic_rings
from tests.examples.scripts import TARGETS, load_script

# script, image, (width, height)
DRAWN = [
    ("draw_olympic_rings.py", "olympic_rings.png", (960, 640)),
    ("draw_ellipse.py", "ellipse.png", (256, 256)),
]


def _load(script: str):
    return load_script(TARGETS / script)


def _pixels(path) -> np.ndarray:
    return np.asarray(Image.open(path), dtype=np.float64) / 255.0


@pytest.mark.parametrize(("script", "image", "size"), DRAWN)
def test_scripts_redraw_the_bundled_images(tmp_path, script, image, size):
    source = (TARGETS / script).read_text()
    assert "import dirax" not in source and "from dirax" not in source
    out = _load(script).main(["--out", str(tmp_path / image)])
    for path in (out, TARGETS / image):
        with Image.open(path) as im:
            assert (im.mode, im.size) == ("RGB", size)
    assert np.mean(np.abs(_pixels(out) - _pixels(TARGETS / image))) < 1e-3
    assert image in (TARGETS / "README.md").read_text()


def test_olympic_target_is_close_to_the_shader_defaults_but_not_identical():
    target = _pixels(TARGETS / "olympic_rings.png")
    render = olympic_rings.render(960, 640)
    differing = np.mean(np.abs(render - target).max(axis=-1) > 0.1)
    assert 0.005 < differing < 0.05  # ring edges a few pixels apart, the rest the same
    np.testing.assert_allclose(target[5, 5], [1.0, 1.0, 1.0])


def test_ellipse_target_is_not_a_circle():
    image = _pixels(TARGETS / "ellipse.png")
    weight = image.max(axis=-1)
    ys, xs = np.nonzero(weight > 0.5)
    eigen = np.linalg.eigvalsh(np.cov(np.stack([xs, ys])))
    assert eigen[1] / eigen[0] == pytest.approx((52 / 44) ** 2, rel=0.05)
    assert image[0, 0].tolist() == [0.0, 0.0, 0.0]
