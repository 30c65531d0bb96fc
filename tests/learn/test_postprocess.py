"""`dirax learn postprocess`: the filters' responses, the target of a tile, a tiny run end to
end, and bad input (an unknown filter)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dirax.cli.main import main
from dirax.errors import LearnError
from dirax.learn.filters import FILTERS, get_filter

TINY = ["--size", "8", "--spp", "2", "--train-tiles", "2", "--val-tiles", "1"]
TINY += ["--test-tiles", "1", "--eval-every", "1", "--batch", "2", "--steps", "1"]


def _image(value) -> np.ndarray:
    return np.broadcast_to(np.asarray(value, np.float64), (1, 24, 24, 3)).copy()


@pytest.mark.parametrize("name", sorted(FILTERS))
def test_a_constant_image(name):
    out = get_filter(name)(_image(0.4))
    assert out.shape == (1, 24, 24, 3) and out.dtype == np.float32
    np.testing.assert_allclose(out, 0.0 if name == "edges" else 0.4, atol=1e-6)


def test_blur_spreads_an_impulse_and_keeps_its_mass():
    image = _image(0.0)
    image[0, 12, 12] = 1.0
    out = get_filter("blur")(image)
    assert np.isclose(out.sum(), 3.0, rtol=1e-4)  # one unit per channel
    assert out[0, 12, 12, 0] < 0.1 and out[0, 12, 15, 0] > 0.01
    np.testing.assert_allclose(out[0, 12, 10], out[0, 12, 14], atol=1e-7)  # symmetric


def test_sharpen_overshoots_at_an_edge():
    image = _image(0.3)
    image[0, :, 12:] = 0.7
    out = get_filter("sharpen")(image)
    assert out[0, 5, 13, 0] > 0.7 + 0.05 and out[0, 5, 10, 0] < 0.3 - 0.05
    assert np.allclose(out[0, 5, 0], 0.3, atol=1e-4) and np.allclose(out[0, 5, -1], 0.7)


def test_edges_find_a_unit_step():
    image = _image(0.0)
    image[0, :, 12:] = 1.0
    out = get_filter("edges")(image)
    assert np.allclose(out[0, 5, 11:13], 1.0) and np.allclose(out[0, 5, :10], 0.0)


def test_an_unknown_filter():
    with pytest.raises(LearnError, match="unknown filter 'sepia': choose one of blur"):
        get_filter("sepia")


def test_a_tile_target_is_the_filter_of_the_whole_image():
    """The reference of a tile rendered past it by the filter's reach and cut back equals
    the filtered larger image there (the margin covers the filter's support)."""
    from dirax.learn.sampling import Camera, renderer
    from dirax.learn.task import Task, TaskSource
    from dirax.shaders import mandelbrot

    chosen = get_filter("blur")
    m = chosen.margin
    params = {
        "cx": np.array([-0.6]),
        "cy": np.array([0.1]),
        "zoom": np.array([0.5]),
        "time": np.array([3.0]),
    }
    task = Task("postprocess", mandelbrot, None, target=chosen, target_margin=m)  # type: ignore[arg-type]
    source = TaskSource.__new__(TaskSource)  # only the reference path: no feature renderer
    source.task, source.program, source.size, source.spp = task, mandelbrot, 8, 1
    got = source.reference([Camera(params, (40.0, 40.0))], np.random.default_rng(0))
    wide = renderer(mandelbrot.graph, 8 + 4 * m, 8 + 4 * m)
    big = wide.supersampled(
        [Camera(params, (40.0 - 2 * m, 40.0 - 2 * m))], 1, np.random.default_rng(0), sigma=0.0
    )
    want = chosen(np.clip(big[..., :3], 0, 1))[:, 2 * m : 2 * m + 8, 2 * m : 2 * m + 8]
    got0 = source.reference([Camera(params, (40.0, 40.0))], _zero_rng())
    np.testing.assert_allclose(got0, want, atol=1e-5)
    assert got.shape == (1, 8, 8, 3)


def _zero_rng():
    class Zero:
        def standard_normal(self, shape):
            return np.zeros(shape)

    return Zero()


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("post") / "mandel"
    status = main(
        ["learn", "postprocess", "mandelbrot", "--filter", "sharpen", *TINY, "--out", str(out)]
    )
    return status, out


def test_tiny_run_writes_the_summary(run):
    status, out = run
    assert status == 0
    summary = json.loads((out / "summary.json").read_text())
    for name in ("trace", "rgb", "rgbx", "input"):
        assert np.isfinite(summary[name]["psnr"]) and 0 < summary[name]["ssim"] <= 1
    assert summary["run"]["application"] == "postprocess"
    assert summary["run"]["filter"] == "sharpen"
    assert (out / "compare.png").is_file() and (out / "checkpoint.npz").is_file()


def test_resume_with_another_filter_is_refused(run, capsys):
    out = run[1]
    args = ["learn", "postprocess", "mandelbrot", "--filter", "blur", *TINY]
    assert main([*args, "--out", str(out), "--resume"]) == 2
    assert "has task" in capsys.readouterr().err


def test_cli_refuses_an_unknown_filter_before_making_the_folder(tmp_path, capsys):
    args = ["learn", "postprocess", "mandelbrot", "--filter", "sepia"]
    assert main([*args, "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert "unknown filter 'sepia'" in err and "sharpen" in err
    assert not (tmp_path / "run").exists()
