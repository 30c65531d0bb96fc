"""`dirax render` in-process: PNG written, params applied, backends agree, --scale."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from dirax.cli.main import main
from dirax.cli.render import to_image
from tests.cli.running import run


def test_render_writes_a_png(capsys, tmp_path):
    target = tmp_path / "c.png"
    out, _ = run(capsys, "render", "circle", "--size", "40x30", "-o", str(target))
    assert str(target) in out
    with Image.open(target) as image:
        assert image.format == "PNG" and image.size == (40, 30) and image.mode == "RGB"


def test_render_default_output_name_and_size(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    run(capsys, "render", "ring")
    with Image.open(tmp_path / "ring.png") as image:
        assert image.size == (256, 256)


def test_params_change_the_image(capsys, tmp_path):
    base, moved = tmp_path / "base.png", tmp_path / "moved.png"
    params = tmp_path / "p.json"
    params.write_text(json.dumps({"cx": 10, "cy": 8.5, "r": 5, "color": [0, 1, 0]}))
    run(capsys, "render", "circle", "--size", "32x24", "-o", str(base))
    run(capsys, "render", "circle", "--size", "32x24", "-o", str(moved), "--params", str(params))
    a, b = np.asarray(Image.open(base)), np.asarray(Image.open(moved))
    assert not np.array_equal(a, b)
    assert tuple(b[8, 10]) == (0, 255, 0)  # the green disk centre
    assert tuple(b[23, 31]) == (0, 0, 0)


def test_numpy_backend_gives_the_same_png(capsys, tmp_path):
    j, n = tmp_path / "j.png", tmp_path / "n.png"
    run(capsys, "render", "rectangle", "--size", "32x32", "-o", str(j))
    run(capsys, "render", "rectangle", "--size", "32x32", "-o", str(n), "--backend", "numpy")
    np.testing.assert_array_equal(np.asarray(Image.open(j)), np.asarray(Image.open(n)))


def test_scalar_program_renders_grey(capsys, tmp_path):
    path = tmp_path / "ramp.py"
    path.write_text(
        "import dirax as dx\n\n@dx.program(params={'w': dx.param(16.0)})\n"
        "def ramp(x, y, p):\n    return x / p.w\n"
    )
    target = tmp_path / "ramp.png"
    run(capsys, "render", f"{path}:ramp", "--size", "16x4", "-o", str(target), "--seed", "3")
    with Image.open(target) as image:
        assert image.mode == "L"
        row = np.asarray(image)[0]
    assert row[0] == round(0.5 / 16 * 255) and row[-1] == round(15.5 / 16 * 255)


@pytest.mark.parametrize(
    "channels, mode", [(None, "L"), (1, "L"), (2, "RGB"), (3, "RGB"), (4, "RGBA")]
)
def test_to_image_modes(channels, mode):
    shape = (3, 5) if channels is None else (3, 5, channels)
    array = np.full(shape, 0.5)
    array[0, 0] = np.nan
    array[0, 1] = 7.0
    image = to_image(array)
    assert image.mode == mode and image.size == (5, 3)
    pixels = np.asarray(image)
    assert pixels.reshape(3, 5, -1)[0, 0, 0] == 0 and pixels.reshape(3, 5, -1)[0, 1, 0] == 255
    if channels == 2:
        assert pixels[..., 2].max() == 0  # B = 0


def test_render_scale_draws_the_whole_layout_smaller(capsys, tmp_path):
    small, full = tmp_path / "s.png", tmp_path / "f.png"
    run(capsys, "render", "olympic_rings", "--scale", "0.25", "-o", str(small))
    run(capsys, "render", "olympic_rings", "-o", str(full))
    a = np.asarray(Image.open(small), dtype=np.float64)
    assert a.shape == (160, 240, 3)
    b = np.asarray(Image.open(full).resize((240, 160), Image.BOX), dtype=np.float64)
    assert np.mean(np.abs(a - b)) < 12  # the same picture, sampled 4x coarser
    assert main(["render", "circle", "--scale", "0", "-o", str(small)]) == 2
    assert "--scale must be in (0, 16]" in capsys.readouterr().err
