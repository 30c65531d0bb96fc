"""Intel Open Image Denoise beside the trace model: the wrapper's shapes, its aux images, its
summary entries, and bad input."""

from __future__ import annotations

import numpy as np
import pytest

from dirax.errors import LearnError
from dirax.learn import oidn
from dirax.learn.layout import FeatureLayout
from dirax.learn.metrics import psnr

pytest.importorskip("pyoidn")  # a dev dependency; dirax runs without it (test below)

H, W = 24, 20


def _noisy(rng, shape=(H, W, 3)):
    yy, xx = np.mgrid[0 : shape[-3], 0 : shape[-2]]
    clean = np.broadcast_to((0.3 + 0.4 * (xx > shape[-2] // 2))[..., None], shape[-3:])
    clean = np.broadcast_to(clean, shape).astype(np.float32)
    return clean, np.clip(clean + 0.15 * rng.standard_normal(shape), 0, 1).astype(np.float32)


def test_a_tiny_image_comes_back_finite_same_shape_and_less_noisy():
    clean, noisy = _noisy(np.random.default_rng(0))
    out = oidn.denoise(noisy)
    assert out.shape == noisy.shape and out.dtype == np.float32 and np.isfinite(out).all()
    assert psnr(out, clean) > psnr(noisy, clean) + 3.0


def test_a_batch_with_albedo_and_normal():
    clean, noisy = _noisy(np.random.default_rng(1), (2, H, W, 3))
    normal = np.zeros_like(noisy)
    normal[..., 2] = 1.0
    out = oidn.denoise(noisy, albedo=clean, normal=normal)
    assert out.shape == (2, H, W, 3) and np.isfinite(out).all()


def test_nan_colour_is_not_passed_on():
    _, noisy = _noisy(np.random.default_rng(2))
    noisy[3, 4] = np.nan
    assert np.isfinite(oidn.denoise(noisy)).all()


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"colour": np.zeros((H, W))}, "shape"),
        ({"colour": np.zeros((H, W, 4))}, "shape"),
        ({"colour": np.zeros((H, W, 3)), "albedo": np.zeros((H, W + 1, 3))}, "colour's shape"),
        ({"colour": np.zeros((H, W, 3)), "normal": np.zeros((H, W, 3))}, "together with an albedo"),
    ],
)
def test_bad_input_says_what_is_wrong(kwargs, message):
    with pytest.raises(LearnError, match=message):
        oidn.denoise(**kwargs)


class _Layout(FeatureLayout):
    """A layout stand-in: channels 0-2 colour, 3-5 normal, 6-8 albedo."""

    def __init__(self, with_aux: bool):
        self.rgb = (0, 1, 2)
        self.auxiliary = {"normal": (3, 4, 5), "albedo": (6, 7, 8)} if with_aux else {}


@pytest.mark.parametrize("with_aux", [False, True])
def test_summary_entries_score_the_output_tile(with_aux):
    rng = np.random.default_rng(3)
    margin = 4
    clean, noisy = _noisy(rng, (2, H, W, 3))
    raw = np.concatenate([noisy, np.zeros_like(noisy), clean], axis=-1)
    raw[..., 5] = 1.0
    reference = clean[:, margin:-margin, margin:-margin]
    got = oidn.entries(_Layout(with_aux), raw, reference, margin)
    assert ("oidn_aux" in got) == with_aux
    for entry in got.values():
        assert entry["psnr"] > psnr(noisy[:, margin:-margin, margin:-margin], reference)
        assert 0 < entry["ssim"] <= 1 and entry["filter"] == "RT"


def test_without_pyoidn_the_entry_is_a_note(monkeypatch):
    monkeypatch.setattr(oidn, "available", lambda: False)
    assert oidn.entries(_Layout(True), np.zeros((1, 8, 8, 9)), np.zeros((1, 8, 8, 3)), 0) == {
        "oidn": {"available": False, "note": oidn.UNAVAILABLE}
    }
    with pytest.raises(LearnError, match="pip install pyoidn"):
        oidn.denoise(np.zeros((H, W, 3), np.float32))
