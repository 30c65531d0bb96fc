"""`dirax learn denoise` end to end on a tiny run: every file, the summary's entries, --resume."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dirax.cli.main import main

TINY = ["--size", "8", "--spp", "2", "--train-tiles", "2", "--val-tiles", "1"]
TINY += ["--test-tiles", "1", "--eval-every", "1", "--batch", "2"]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("learn") / "mandel"
    status = main(["learn", "denoise", "mandelbrot", "--steps", "1", *TINY, "--out", str(out)])
    return status, out


def test_writes_every_file(run):
    status, out = run
    assert status == 0
    for name in ("summary.json", "compare.png", "curves.png", "checkpoint.npz", "whitening.npz"):
        assert (out / name).is_file(), name


def test_summary_has_every_model_with_psnr_and_ssim(run):
    summary = json.loads((run[1] / "summary.json").read_text())
    for name in ("trace", "rgb", "rgbx", "input"):
        assert np.isfinite(summary[name]["psnr"]) and 0 < summary[name]["ssim"] <= 1
    assert summary["rgbx"]["same_as"] == "rgb"  # mandelbrot has no normal, depth, albedo
    assert summary["run"]["features"] == "trace" and summary["run"]["channels"] > 20
    # equal weights: the RGB baseline's K is matched to the trace model (one unit of K)
    assert abs(summary["trace"]["weights"] - summary["rgb"]["weights"]) <= 5 + 48
    assert "cannot be downloaded" in summary["run"]["lpips"]


def test_compare_has_five_panels(run):
    from PIL import Image

    width, height = Image.open(run[1] / "compare.png").size
    assert width > 4.5 * (height - 14)


def test_resume_continues_from_the_checkpoint(run, capsys):
    out = run[1]
    before = json.loads((out / "summary.json").read_text())
    args = ["learn", "denoise", "mandelbrot", "--steps", "2", *TINY, "--out", str(out)]
    assert main([*args, "--resume"]) == 0
    after = json.loads((out / "summary.json").read_text())
    assert before["run"]["steps"] == 1 and after["run"]["steps"] == 2
    assert "trace  PSNR" in capsys.readouterr().out
    with np.load(out / "checkpoint.npz") as data:
        meta = json.loads(str(data["__meta__"]))
    assert [s for s, _ in meta["models"]["trace"]["curve"]] == [0, 1, 2]
