"""The files `dirax learn denoise` writes: summary.json, compare.png, curves.png.

Sits at the end of `dirax.learn`. compare.png shows one test tile as
input | RGB | RGBx | trace | reference (each labelled), curves.png the validation PSNR of
each model against the step. Images are clipped to [0, 1] and written as 8-bit sRGB values,
as the program outputs them (no colour conversion). Every file is written through
`dirax.optimize.rundir` (atomic; a `--force` run replaces the earlier one only here).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from dirax.optimize import rundir

PANELS = ("input", "rgb", "rgbx", "trace", "reference")


def write_summary(folder: Path, summary: dict) -> Path:
    return rundir.write_text(folder / "summary.json", json.dumps(summary, indent=2) + "\n")


def write_compare(folder: Path, images: dict[str, np.ndarray], scale: int = 1) -> Path:
    """One row of labelled panels (H, W, 3) in PANELS order."""
    from PIL import Image, ImageDraw

    tiles = [np.clip(np.nan_to_num(images[k]), 0.0, 1.0) for k in PANELS]
    h, w = tiles[0].shape[:2]
    scale = max(scale, int(np.ceil(96 / max(w, 1))))  # tiny tiles are enlarged to be seen
    label = 14
    sheet = Image.new("RGB", (len(tiles) * (w * scale + 4), h * scale + label), (255, 255, 255))
    draw = ImageDraw.Draw(sheet)
    for i, (name, tile) in enumerate(zip(PANELS, tiles, strict=True)):
        img = Image.fromarray((tile * 255 + 0.5).astype(np.uint8)).resize(
            (w * scale, h * scale), Image.Resampling.NEAREST
        )
        x = i * (w * scale + 4)
        sheet.paste(img, (x, label))
        draw.text((x + 2, 1), name, fill=(0, 0, 0))
    return rundir.atomic_write(folder / "compare.png", lambda handle: sheet.save(handle, "PNG"))


def write_curves(folder: Path, curves: dict[str, list], input_psnr: float) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for name, curve in curves.items():
        if curve:
            steps, values = zip(*curve, strict=True)
            ax.plot(steps, values, marker="o", markersize=3, label=name)
    ax.axhline(input_psnr, color="gray", linestyle="--", label="1-spp input")
    ax.set_xlabel("step")
    ax.set_ylabel("validation PSNR (dB)")
    ax.legend()
    ax.grid(alpha=0.3)
    return write_figure(fig, folder / "curves.png")


def write_figure(fig, path: Path) -> Path:
    """A matplotlib figure written whole (atomically) as a PNG, then closed."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    try:
        return rundir.atomic_write(path, lambda handle: fig.savefig(handle, format="png", dpi=100))
    finally:
        plt.close(fig)
