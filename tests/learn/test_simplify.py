"""`dirax learn simplify`: loop perforation keeps N iterations, a tiny run end to end, the
analysis of its trace model, and bad input (no loop, N not below the bound, a folder of
another application)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import dirax as dx
from dirax.cli.main import main
from dirax.shaders import mandelbrot
from dirax.transforms.perforate import PerforationError, loop_bounds

TINY = ["--size", "8", "--spp", "2", "--train-tiles", "2", "--val-tiles", "1"]
TINY += ["--test-tiles", "1", "--eval-every", "1", "--batch", "2", "--steps", "1"]
PARAMS = {"cx": -0.6, "cy": 0.1, "zoom": 0.5, "time": 3.0}


def _mandelbrot_by_hand(iterations: int):
    """mandelbrot.py's shader with its loop written for `iterations` (the rest as is: the
    palette and the 'inside' test still use the full bound, 20)."""
    full, width, height = 20, 128, 128

    @dx.program(
        params={
            "cx": dx.param(-0.75),
            "cy": dx.param(0.0),
            "zoom": dx.param(1.3),
            "time": dx.param(0.0),
        },
        axes=("x", "y"),
        size=(width, height),
    )
    def by_hand(x, y, p):
        span = dx.exp(p.zoom * math.log(2.0)) / width
        c_re = p.cx + (x - 0.5 * width) * span
        c_im = p.cy - (y - 0.5 * height) * span
        z_re, z_im, count = c_re, c_im, 0.0
        for _ in range(iterations):
            escaped = z_re * z_re + z_im * z_im > 4.0
            next_re = z_re * z_re - z_im * z_im + c_re
            next_im = 2.0 * z_re * z_im + c_im
            z_re = dx.select(escaped, z_re, next_re)
            z_im = dx.select(escaped, z_im, next_im)
            count = count + dx.select(escaped, 0.0, 1.0)
        inside = count > full - 0.5
        band = dx.mod(z_re * z_re + z_im * z_im, 4.0) / 4.0
        phase = 0.15 * count + 0.2 * p.time + 0.5 * band
        rgb = [0.5 + 0.5 * dx.cos(6.2831853 * (phase + shift)) for shift in (0.0, 0.33, 0.67)]
        return dx.vec3(*(dx.select(inside, 0.0, v) for v in rgb))

    return by_hand


@pytest.mark.parametrize("keep", [2, 10])
def test_perforation_keeps_n_iterations(keep):
    perforated = mandelbrot.derive(keep_iterations=keep)
    assert perforated.name == f"mandelbrot+keep{keep}"
    got = perforated.render(48, 48, params=PARAMS)
    want = _mandelbrot_by_hand(keep).render(48, 48, params=PARAMS)
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6)
    assert len(perforated.graph.nodes) < len(mandelbrot.graph.nodes)


def test_perforation_changes_the_picture():
    got = mandelbrot.derive(keep_iterations=10).render(48, 48, params=PARAMS)
    assert np.abs(got - mandelbrot.render(48, 48, params=PARAMS)).max() > 0.1


def test_loop_bound_is_the_loops_iterations():
    assert [b for _, b in loop_bounds(mandelbrot.graph)] == [20]


def test_a_program_without_a_loop_is_refused():
    from dirax.shaders import circle

    with pytest.raises(PerforationError, match="no loop to perforate"):
        circle.derive(keep_iterations=3).graph  # noqa: B018


@pytest.mark.parametrize("keep", [0, 20, 25])
def test_a_count_not_below_the_bound_is_refused(keep):
    with pytest.raises(PerforationError, match="between 2 and 19.*loop bound: 20"):
        mandelbrot.derive(keep_iterations=keep).graph  # noqa: B018


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("simplify") / "mandel"
    status = main(
        ["learn", "simplify", "mandelbrot", "--keep-iterations", "10", *TINY, "--out", str(out)]
    )
    return status, out


def test_tiny_run_writes_the_summary(run):
    status, out = run
    assert status == 0
    for name in ("summary.json", "compare.png", "curves.png", "checkpoint.npz", "whitening.npz"):
        assert (out / name).is_file(), name
    summary = json.loads((out / "summary.json").read_text())
    for name in ("trace", "rgb", "rgbx", "input"):
        assert np.isfinite(summary[name]["psnr"]) and 0 < summary[name]["ssim"] <= 1
    assert summary["run"]["application"] == "simplify"
    assert summary["run"]["keep_iterations"] == 10
    assert summary["run"]["input_program"] == "mandelbrot+keep10"
    assert summary["run"]["program"] == "mandelbrot"  # the target: the full shader
    assert abs(summary["trace"]["weights"] - summary["rgb"]["weights"]) <= 5 + 48


def test_analyze_ranks_the_trace_channels(run, capsys):
    out = run[1]
    assert main(["learn", "analyze", str(out), "--top", "3"]) == 0
    result = json.loads((out / "importance.json").read_text())
    channels = result["trace_channels"]
    assert len(result["theta"]) == channels + 2  # and the two sub-pixel offsets
    assert all(t >= 0 for t in result["theta"]) and max(result["theta"]) > 0
    assert [r["theta"] for r in result["top"]] == sorted(result["theta"], reverse=True)[:3]
    assert "feature importance" in capsys.readouterr().out


def test_resume_of_another_applications_folder_is_refused(run, capsys):
    out = run[1]
    saved = (out / "checkpoint.npz").read_bytes()
    args = ["mandelbrot", *TINY, "--out", str(out), "--resume"]
    assert main(["learn", "denoise", *args]) == 2
    err = capsys.readouterr().err
    assert "is a `dirax learn simplify` run" in err and "this is `dirax learn denoise`" in err
    assert main(["learn", "simplify", "--keep-iterations", "5", *args]) == 2
    assert "another trace layout" in capsys.readouterr().err  # another perforation
    assert (out / "checkpoint.npz").read_bytes() == saved


def test_cli_refuses_no_loop_and_bad_counts_before_making_the_folder(tmp_path, capsys):
    assert main(["learn", "simplify", "circle", "--out", str(tmp_path / "a")]) == 2
    assert "no loop to perforate" in capsys.readouterr().err
    args = ["learn", "simplify", "mandelbrot", "--out", str(tmp_path / "b")]
    assert main([*args, "--keep-iterations", "20"]) == 2
    assert "between 2 and 19" in capsys.readouterr().err
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_analyze_without_a_run(tmp_path, capsys):
    assert main(["learn", "analyze", str(tmp_path)]) == 2
    assert "no finished `dirax learn` run" in capsys.readouterr().err
