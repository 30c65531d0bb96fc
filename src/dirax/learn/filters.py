"""Post-processing filters of `dirax learn postprocess` (ch. 6 §6.5.3, spec §8.3).

Sits under the applications of `dirax.learn`: a `Filter` maps references (B, H, W, 3) in
[0, 1] to filtered images, clipped to [0, 1], with SciPy's separable image filters. Each
says how many pixels of context it reads past a tile (`margin`), so the training target of a
tile is the filter of a reference rendered `margin` pixels larger, cut back to the tile:
exactly what filtering the whole supersampled image would give there.

- "blur": Gaussian blur, σ = 2 px. The chapter's defocus blur (Rokita) blends Gaussians by
  per-pixel depth; dirax's plane shaders have one depth, where it is a single Gaussian.
- "sharpen": unsharp masking, I + a·(I − G_σ * I) with σ = 1.5 px, a = 1: the detail above
  the blur's scale is doubled, as the chapter's local-Laplacian sharpening boosts detail.
- "edges": stylisation by edge detection, the Sobel gradient magnitude per channel,
  |∇I| = sqrt((S_x * I)² + (S_y * I)²) / 4 (a unit step gives 1).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from dirax.errors import LearnError

BLUR_SIGMA = 2.0
SHARPEN_SIGMA = 1.5
SHARPEN_AMOUNT = 1.0
TRUNCATE = 4.0  # scipy's Gaussian reaches 4 σ: the context a Gaussian filter reads
SOBEL_STEP = 4.0  # the Sobel response to a unit step: (1 + 2 + 1) x (1 - 0)


def _gaussian(images: np.ndarray, sigma: float) -> np.ndarray:
    """Each image's channels blurred over its two pixel axes (not across images/channels)."""
    from scipy import ndimage

    return ndimage.gaussian_filter(
        images, sigma=(0.0, sigma, sigma, 0.0), mode="nearest", truncate=TRUNCATE
    )


def blur(images: np.ndarray) -> np.ndarray:
    return _gaussian(images, BLUR_SIGMA)


def sharpen(images: np.ndarray) -> np.ndarray:
    return images + SHARPEN_AMOUNT * (images - _gaussian(images, SHARPEN_SIGMA))


def edges(images: np.ndarray) -> np.ndarray:
    from scipy import ndimage

    gx = ndimage.sobel(images, axis=2, mode="nearest")
    gy = ndimage.sobel(images, axis=1, mode="nearest")
    return np.hypot(gx, gy) / SOBEL_STEP


@dataclass(frozen=True)
class Filter:
    name: str
    apply: Callable[[np.ndarray], np.ndarray]
    margin: int  # pixels read past the tile on each side
    description: str

    def __call__(self, images) -> np.ndarray:
        """(B, H, W, 3) in [0, 1] -> the filtered images, clipped to [0, 1], float32."""
        images = np.asarray(images, np.float64)
        if images.ndim != 4:
            raise ValueError(f"filters take (B, H, W, C) images, got shape {images.shape}")
        return np.clip(self.apply(images), 0.0, 1.0).astype(np.float32)


def _reach(sigma: float) -> int:
    return int(np.ceil(TRUNCATE * sigma))


FILTERS = {
    f.name: f
    for f in (
        Filter("blur", blur, _reach(BLUR_SIGMA), f"Gaussian blur, σ {BLUR_SIGMA} px"),
        Filter(
            "sharpen",
            sharpen,
            _reach(SHARPEN_SIGMA),
            f"unsharp mask, σ {SHARPEN_SIGMA} px, amount {SHARPEN_AMOUNT}",
        ),
        Filter("edges", edges, 1, "Sobel gradient magnitude per channel"),
    )
}


def get_filter(name: str) -> Filter:
    """The filter called `name`; LearnError naming the filters there are otherwise."""
    try:
        return FILTERS[name]
    except KeyError:
        raise LearnError(
            f"unknown filter {name!r}: choose one of {', '.join(FILTERS)} (--filter)"
        ) from None
