"""Antialiasing by program smoothing: aliased | smoothed | supersampled, for a checkerboard plane.

Renders `docs/images/smoothing_checker.png` (run from the repository root):

    python examples/smoothing_strip.py

The plane recedes towards the horizon at the top, so its cells shrink below a pixel and a
one-sample render aliases (moire). `dx.smooth` compiles the program's Gaussian-convolved
approximation (sigma = 0.5 px), still one sample per pixel. The ground truth averages 16 x 16
samples per pixel (the same program rendered 16x larger: `zoom` rescales its coordinates).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

import dirax as dx

W, H, SS = 320, 160, 16


@dx.program(params={"zoom": dx.param(1.0, lo=0.1, hi=64.0)})
def checker_plane(x, y, p):
    u, v = x / p.zoom, y / p.zoom  # pixel coordinates of the 320 x 160 image
    depth = 400.0 / (v + 6.0)  # a ground plane seen from above it: far at the top
    s = (u - 160.0) * depth / 60.0
    t = depth
    light_s = dx.fract(s * 0.5) < 0.5
    light_t = dx.fract(t * 0.5) < 0.5
    return dx.select(light_s, dx.select(light_t, 0.9, 0.1), dx.select(light_t, 0.1, 0.9))


def render_strip(path: Path) -> dict:
    aliased = checker_plane.render(W, H)
    smoothed = dx.smooth(checker_plane, sigma=0.5).render(W, H)
    big = checker_plane.render(W * SS, H * SS, {"zoom": float(SS)})
    truth = big.reshape(H, SS, W, SS).mean(axis=(1, 3))
    gap = np.ones((H, 4))
    strip = np.concatenate([aliased, gap, smoothed, gap, truth], axis=1)
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray((np.clip(strip, 0, 1) * 255).round().astype(np.uint8)).save(path)

    def rms(img):
        return float(np.sqrt(np.mean((img - truth) ** 2)))

    return {"aliased": rms(aliased), "smoothed": rms(smoothed)}


if __name__ == "__main__":
    out = Path(__file__).resolve().parents[1] / "docs" / "images" / "smoothing_checker.png"
    errors = render_strip(out)
    print(f"wrote {out}")
    print(
        f"RMS error vs 16x16 supersampling: aliased {errors['aliased']:.4f}, "
        f"smoothed {errors['smoothed']:.4f}"
    )
