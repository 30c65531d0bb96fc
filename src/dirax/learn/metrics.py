"""Image metrics of `dirax.learn` (spec §7): PSNR and SSIM through dm-pix, LPIPS as a slot.

Images are (…, H, W, 3) in [0, 1], clipped first (as 8-bit PNGs would be). LPIPS needs
ImageNet-pretrained AlexNet weights that cannot be downloaded here (spec §12): `lpips` raises
a clear error and the reports leave it out unless a caller supplies a scorer.
"""

from __future__ import annotations

import numpy as np

from dirax.errors import DiraxError

LPIPS_UNAVAILABLE = (
    "LPIPS needs ImageNet-pretrained AlexNet weights, which cannot be downloaded on this "
    "machine (no network at run time); dirax reports PSNR and SSIM only"
)


def _clipped(a) -> np.ndarray:
    return np.clip(np.nan_to_num(np.asarray(a, np.float32), nan=0.0), 0.0, 1.0)


def psnr(estimate, reference) -> float:
    """Mean over images of 10·log10(1 / MSE) (dm_pix.psnr, max value 1)."""
    import dm_pix

    return float(np.mean(dm_pix.psnr(_clipped(estimate), _clipped(reference))))


def ssim(estimate, reference) -> float:
    """Mean SSIM (dm_pix.ssim: Gaussian window 11, σ 1.5, max value 1)."""
    import dm_pix

    return float(np.mean(dm_pix.ssim(_clipped(estimate), _clipped(reference), max_val=1.0)))


def lpips(estimate, reference) -> float:
    """The LPIPS slot: off, its weights cannot be fetched here."""
    raise DiraxError(LPIPS_UNAVAILABLE)


def scores(estimate, reference) -> dict[str, float]:
    return {"psnr": psnr(estimate, reference), "ssim": ssim(estimate, reference)}
