"""`fit` with every output shape, a program it cannot fit, and fits that turn NaN.

A scalar program fits an RGB target as grey, vec2 its red and green, vec4 its alpha (or the
background when it has none), and each says so; a 1-D program gets a message about the fit;
when every restart turns NaN the fit stops with exit 2 naming the node and the line, the
checkpoint kept; a NaN in the target is refused before anything compiles. Fits are tiny
(16x16, one or two restarts, a few iterations, plain AD) so that each compiles in seconds.
"""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest

import dirax as dx
import dirax.optimize.session as session
from dirax.cli.main import main
from dirax.errors import FitError, ImageError
from dirax.optimize import checkpoint
from dirax.optimize.channels import luma, match_channels
from dirax.optimize.fit import psnr_of_mse
from dirax.optimize.images import save_png

SIZE = (16, 16)
CHEAP = dict(
    size=SIZE,
    restarts=1,
    iters=6,
    seed=3,
    method="ad",
    random_variables=False,
    prune=False,
    result_supersample=1,
)
P = {"cx": dx.param(8.0, 0.0, 16.0), "r": dx.param(5.0, 1.0, 8.0)}


@dx.program(params=P, size=SIZE)
def grey_disk(x, y, p):
    """A white disk on black: a scalar program."""
    return dx.select(dx.length(dx.vec2(x - p.cx, y - 8.0)) < p.r, 1.0, 0.0)


@dx.program(params=P, size=SIZE)
def rg_disk(x, y, p):
    """A vec2 program."""
    inside = dx.length(dx.vec2(x - p.cx, y - 8.0)) < p.r
    return dx.select(inside, dx.vec2(0.9, 0.4), dx.vec2(0.1, 0.0))


@dx.program(params=P, size=SIZE)
def rgba_disk(x, y, p):
    """A vec4 program: an opaque orange disk, transparent elsewhere."""
    inside = dx.length(dx.vec2(x - p.cx, y - 8.0)) < p.r
    return dx.select(inside, dx.vec4(0.9, 0.5, 0.1, 1.0), dx.vec4(0.0, 0.0, 0.0, 0.0))


@dx.program(params=P, axes=("x",))
def line(x, p):
    """A 1-D program."""
    return dx.select(x < p.cx, 1.0, 0.0)


def _disk(cx=7.0, r=4.5, colour=(0.9, 0.5, 0.1), alpha=False) -> np.ndarray:
    ys, xs = np.mgrid[0:16, 0:16] + 0.5
    inside = ((xs - cx) ** 2 + (ys - 8.0) ** 2 < r**2)[..., None]
    rgb = np.where(inside, np.asarray(colour, np.float32), np.float32(0.0))
    if not alpha:
        return rgb.astype(np.float32)
    return np.concatenate([rgb, inside.astype(np.float32)], axis=-1)


def _rendered_mse(result, compared, target) -> float:
    image = np.asarray(result.program.render(*SIZE, result.params), np.float32)
    return float(np.mean((compared(image) - target) ** 2))


def test_scalar_program_fits_an_rgb_target_as_grey(capsys):
    target = _disk()
    result = session.fit(grey_disk, target, progress=True, **CHEAP)
    assert "a scalar program: compared with the target's grey" in capsys.readouterr().out
    assert result.comparison == "grey" and result.image.shape == (16, 16, 3)
    expected = _rendered_mse(result, lambda im: im[..., None], luma(target)[..., None])
    assert result.mse == pytest.approx(expected, rel=1e-5)
    np.testing.assert_allclose(result.target[..., 0], luma(target), atol=1e-6)


def test_vec2_program_is_compared_with_red_and_green(capsys):
    target = _disk()
    result = session.fit(rg_disk, target, progress=True, **CHEAP)
    assert "red and green channels" in capsys.readouterr().out
    assert result.comparison == "rg"
    assert result.mse == pytest.approx(_rendered_mse(result, lambda im: im, target[..., :2]))
    assert np.all(result.image[..., 2] == 0)  # drawn as dirax render draws it: blue 0


def test_vec4_program_against_the_target_alpha(capsys):
    target = _disk(alpha=True)
    result = session.fit(rgba_disk, target, progress=True, **CHEAP)
    assert "alpha included" in capsys.readouterr().out
    assert result.comparison == "rgba"

    def premultiplied(rgba):
        return np.concatenate([rgba[..., :3] * rgba[..., 3:], rgba[..., 3:]], axis=-1)

    expected = _rendered_mse(result, premultiplied, premultiplied(target))
    assert result.mse == pytest.approx(expected, rel=1e-5)


def test_vec4_program_without_target_alpha_is_composited_over_white(capsys):
    target = _disk(colour=(0.2, 0.4, 0.8))
    result = session.fit(rgba_disk, target, progress=True, **CHEAP)
    assert "composited over a white background" in capsys.readouterr().out
    assert result.comparison == "over"

    def over_white(rgba):
        return rgba[..., :3] * rgba[..., 3:] + (1.0 - rgba[..., 3:])

    assert result.mse == pytest.approx(_rendered_mse(result, over_white, target), rel=1e-5)


def test_grey_target_needs_no_note():
    assert match_channels(0, np.full((4, 4, 3), 0.3, np.float32)).note is None
    with pytest.raises(FitError, match="scalar, vec2, vec3 or vec4"):
        match_channels(5, np.zeros((4, 4, 3), np.float32))


def test_one_dimensional_program_gets_a_message_about_the_fit():
    with pytest.raises(FitError, match=r"2-D program over x, y.*'line' has the axes \('x',\)"):
        session.fit(line, _disk(), **CHEAP)


def test_nan_in_the_target_is_refused_before_compiling(monkeypatch, tmp_path):
    def no_compile(*args, **kwargs):
        raise AssertionError("compiled although the target holds NaN")

    monkeypatch.setattr(session, "compile_step", no_compile)
    target = _disk()
    target[3, 5, 1] = np.nan
    with pytest.raises(ImageError, match=r"1 NaN/Inf values \(the first at row 3, column 5\)"):
        session.fit(grey_disk, target, out=tmp_path / "fit", **CHEAP)
    assert not (tmp_path / "fit").exists()


def test_psnr_of_non_finite_errors():
    assert psnr_of_mse(math.inf) == -math.inf
    assert math.isnan(psnr_of_mse(math.nan))
    assert psnr_of_mse(0.0) == math.inf and psnr_of_mse(0.01) == pytest.approx(20.0)


NAN_PROGRAM = """
import dirax as dx

@dx.program(params={"r": dx.param(3.0, 1.0, 8.0)}, size=(16, 16))
def root_of_negative(x, y, p):
    v = dx.sqrt(-p.r - x)
    return dx.vec3(v, v, v)
"""


def test_all_nan_fit_exits_2_naming_the_node_and_keeps_the_checkpoint(tmp_path, capsys):
    source = tmp_path / "nan_shader.py"
    source.write_text(textwrap.dedent(NAN_PROGRAM))
    target = tmp_path / "disk.png"
    save_png(target, _disk())
    out = tmp_path / "fit"
    argv = ["fit", str(source), "--target", str(target), "--size", "16x16", "--out", str(out)]
    argv += ["--restarts", "2", "--iters", "4", "--method", "ad", "--no-random", "--quiet"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("dirax: error: every restart's loss")
    assert "first node to do so is sqrt" in err
    assert f"{source}:6" in err and "v = dx.sqrt(-p.r - x)" in err
    assert f"The checkpoint in {out} holds the fit up to there" in err
    with np.load(out / checkpoint.CHECKPOINT) as saved:  # whole, readable, every restart out
        assert saved["status"].tolist() == [2, 2]
    assert not list(out.glob("*.tmp"))
