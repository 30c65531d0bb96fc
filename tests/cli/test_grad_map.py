"""`dirax grad-map`: a red/blue PNG of d pixel / d parameter (Aδ sees the edges, AD does not)."""

from __future__ import annotations

import numpy as np
from PIL import Image

from tests.cli.running import run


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


def test_grad_map_root_lights_only_the_pixels_the_edge_crosses(capsys, tmp_path):
    # a disk's rim: root puts it in the pixels the circle crosses (159 here), the averaging
    # spreads it over the samples on both sides of each crossing (226)
    lit = {}
    params = tmp_path / "params.json"
    params.write_text('{"cx": 32.3, "cy": 31.8, "r": 20.0}')
    for assignment in ("root", "average"):
        out_png = tmp_path / f"{assignment}.png"
        run(
            capsys,
            *("grad-map", "circle", "--param", "r", "--size", "64x64", "--params", str(params)),
            *("--assignment", assignment, "--backend", "numpy", "-o", str(out_png)),
        )
        lit[assignment] = int((np.asarray(Image.open(out_png)).sum(axis=-1) > 0).sum())
    assert 1.3 * lit["root"] < lit["average"]
