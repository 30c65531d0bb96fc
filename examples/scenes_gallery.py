"""The ch. 5 benchmark scenes: the seven base shaders aliased | smoothed | supersampled.

Renders, from the repository root,

    python examples/scenes_gallery.py

- `docs/images/scenes_gallery.png`: each base shader on the plane at 240 x 160, one sample per
  pixel (left), `dx.smooth` with its defaults, still one sample per pixel (middle), and 16 x 16
  box supersampling (right), with the RMS errors against the right-hand image printed;
- `docs/images/scenes_variants.png`: checkerboard on the three geometries (rows) with the
  three parallax mappings (columns), aliased, at time 0.3;
- `docs/images/scenes_sphere.png`, `scenes_hyperboloid.png`: checkerboard, circles and zigzag
  on the curved geometries, as in the first image (whole-image errors, silhouettes included:
  the smoothed scenes keep the hit mask exact, so silhouettes stay aliased).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

import dirax as dx
from dirax.scenes import GEOMETRIES, PARALLAX, SHADER_NAMES, scene

W, H, SS = 240, 160, 16
GAP = 4
CURVED_SHADERS = ("checkerboard", "circles", "zigzag")


def label(draw: ImageDraw.ImageDraw, xy, text: str) -> None:
    """White text on a black box, readable on any picture."""
    left, top, right, bottom = draw.textbbox(xy, text)
    draw.rectangle((left - 2, top - 2, right + 2, bottom + 2), fill=(0, 0, 0))
    draw.text(xy, text, fill=(255, 255, 255))


def to_pixels(image: np.ndarray) -> np.ndarray:
    return (np.clip(image, 0.0, 1.0) * 255).round().astype(np.uint8)


def supersampled(name: str, geometry: str = "plane") -> np.ndarray:
    """The mean of SS x SS samples per pixel: the same picture rendered SS times larger, in
    bands of SS rows (one compiled program, the band a parameter) so memory stays small."""
    big = scene(name, geometry, size=(W * SS, H * SS))
    params = {"time": dx.param(0.0, lo=0.0, hi=1.0), "band": dx.param(0.0, lo=0.0, hi=H)}

    @dx.program(params=params)
    def band_of_rows(x, y, p):
        return big.fn(x, y + p.band * SS, p)

    rows = []
    for band in range(H):
        part = band_of_rows.evaluate((W * SS, SS), {"band": float(band)})
        rows.append(part.reshape(1, SS, W, SS, 3).mean(axis=(1, 3)))
    return np.concatenate(rows, axis=0)


def gallery(path: Path, shaders=SHADER_NAMES, geometry="plane") -> dict:
    errors = {}
    rows = []
    for name in shaders:
        prog = scene(name, geometry, size=(W, H))
        aliased = prog.render(W, H)
        smoothed = dx.smooth(prog).render(W, H)
        truth = supersampled(name, geometry)
        errors[name] = tuple(
            float(np.sqrt(np.mean((np.clip(img, 0, 1) - np.clip(truth, 0, 1)) ** 2)))
            for img in (aliased, smoothed)
        )
        gap = np.ones((H, GAP, 3))
        rows.append(np.concatenate([aliased, gap, smoothed, gap, truth], axis=1))
        rows.append(np.ones((GAP, rows[-1].shape[1], 3)))
    picture = Image.fromarray(to_pixels(np.concatenate(rows[:-1], axis=0)))
    draw = ImageDraw.Draw(picture)
    for i, name in enumerate(shaders):
        a, s = errors[name]
        top = i * (H + GAP) + 3
        where = "" if geometry == "plane" else f" ({geometry})"
        label(draw, (5, top), f"{name}{where}  aliased  RMS {a:.3f}")
        label(draw, (W + GAP + 5, top), f"dx.smooth  RMS {s:.3f}")
        label(draw, (2 * (W + GAP) + 5, top), "16x16 supersampled")
    path.parent.mkdir(parents=True, exist_ok=True)
    picture.save(path)
    return errors


def variants(path: Path) -> None:
    rows = []
    for geometry in GEOMETRIES:
        tiles = []
        for parallax in PARALLAX:
            tiles.append(
                scene("checkerboard", geometry, parallax, size=(W, H)).render(W, H, {"time": 0.3})
            )
            tiles.append(np.ones((H, GAP, 3)))
        rows.append(np.concatenate(tiles[:-1], axis=1))
        rows.append(np.ones((GAP, rows[-1].shape[1], 3)))
    picture = Image.fromarray(to_pixels(np.concatenate(rows[:-1], axis=0)))
    draw = ImageDraw.Draw(picture)
    for r, geometry in enumerate(GEOMETRIES):
        for c, parallax in enumerate(PARALLAX):
            label(draw, (c * (W + GAP) + 5, r * (H + GAP) + 3), f"{geometry} / {parallax}")
    picture.save(path)


if __name__ == "__main__":
    images = Path(__file__).resolve().parents[1] / "docs" / "images"
    errors = gallery(images / "scenes_gallery.png")
    variants(images / "scenes_variants.png")
    curved = {
        geometry: gallery(images / f"scenes_{geometry}.png", CURVED_SHADERS, geometry)
        for geometry in ("sphere", "hyperboloid")
    }
    print(
        f"wrote scenes_gallery.png, scenes_variants.png, scenes_sphere.png and "
        f"scenes_hyperboloid.png in {images}"
    )
    print("RMS error vs 16x16 supersampling (aliased -> smoothed):")
    for where, table in {"plane": errors, **curved}.items():
        for name, (a, s) in table.items():
            print(f"  {where:11s} {name:15s} {a:.4f} -> {s:.4f}  ({s / a:.2f}x)")
