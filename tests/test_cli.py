"""The `dirax` command line in-process: list, info and render (PNG written, params applied)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from dirax.cli import main, parse_size, to_image
from dirax.shaders import BUILTINS


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    assert code == 0, err
    return out, err


def test_list_shows_every_builtin_with_description_and_counts(capsys):
    out, _ = run(capsys, "list")
    lines = out.strip().splitlines()
    assert len(lines) == len(BUILTINS)
    for name, line in zip(BUILTINS, lines, strict=True):
        assert line.startswith(name)
    rings = next(line for line in lines if line.startswith("olympic_rings"))
    assert "50 params (80 values)" in rings and "Ten interlocking rings" in rings
    circle = next(line for line in lines if line.startswith("circle"))
    assert "4 params (6 values)" in circle and "filled disk" in circle


def test_info_mentions_dirac_params(capsys):
    out, _ = run(capsys, "info", "circle")
    assert "program   circle" in out
    assert "axes      x, y" in out
    assert "Dirac params (move a discontinuity): cx, cy, r" in out
    assert "output continuity: discontinuous" in out
    color = next(line for line in out.splitlines() if line.strip().startswith("color"))
    assert "vec3" in color and "range [0, 1]" in color and "Dirac" not in color
    assert "nodes     " in out and "select" in out


def test_info_dump_prints_ir(capsys):
    out, _ = run(capsys, "info", "ring", "--dump")
    assert "graph ring(axes: x, y" in out and "out channel2 =" in out and "ring.py:" in out


def test_info_of_a_file(capsys, tmp_path):
    path = tmp_path / "grey.py"
    path.write_text(
        "import dirax as dx\n\n@dx.program(params={'g': dx.param(0.5, lo=0, hi=1)})\n"
        "def grey(x, y, p):\n    '''Flat grey.'''\n    return p.g\n"
    )
    out, _ = run(capsys, "info", str(path))
    assert "program   grey" in out and "Flat grey." in out
    assert "Dirac params (move a discontinuity): none" in out
    assert "output continuity: continuous" in out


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


def test_parse_size():
    assert parse_size("960x640") == (960, 640)
    assert parse_size("7X9") == (7, 9)


def test_grad_map_writes_a_signed_image(capsys, tmp_path):
    out_png = tmp_path / "dr.png"
    out, _ = run(capsys, "grad-map", "circle", "--param", "r", "-o", str(out_png))
    assert "sum over pixels" in out
    pixels = np.asarray(Image.open(out_png))
    assert pixels.shape == (256, 256, 3)
    assert pixels[..., 0].max() > 200  # growing r brightens the rim: red
    assert pixels[..., 2].max() == 0  # and darkens nothing
    assert (pixels.sum(axis=-1) == 0).mean() > 0.9  # away from the edge: zero


def test_grad_map_with_ad_is_black_at_the_edges(capsys, tmp_path):
    out_png = tmp_path / "ad.png"
    run(capsys, "grad-map", "circle", "--param", "r", "--method", "ad", "-o", str(out_png))
    assert np.asarray(Image.open(out_png)).max() == 0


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


def test_list_shows_each_programs_first_sentence():
    from dirax.cli import _first_line

    doc = """A disk lit by one
    directional light (see ch. 5 of the text). More detail.

    Second paragraph."""
    assert _first_line(doc) == "A disk lit by one directional light (see ch. 5 of the text)."
    assert _first_line(None) == "(no description)"
    long = _first_line("word " * 40)
    assert long.endswith(" ...") and len(long) <= 114
