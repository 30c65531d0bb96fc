"""Target images for fitting: read, flatten, resize; and write rendered results as PNG.

The first step of `dirax fit`: whatever the user hands in (8- or 16-bit PNG, JPEG, grey,
palette, RGBA) becomes an (H, W, 3) float32 array in [0, 1] at the render size. Transparency is
composited onto the background colour, since most shaders draw an opaque picture; with
`keep_alpha` (a vec4 program's fit, `optimize.channels`) an image with alpha stays (H, W, 4)
straight RGBA. Non-finite values (a float array handed to `dx.fit`) are refused here.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dirax.errors import ImageError, warn_user

MAX_DEFAULT_WIDTH = 480
ASPECT_TOLERANCE = 0.01


class AspectWarning(UserWarning):
    """The target's aspect ratio differs from the render size's; it was stretched."""


def _as_float(image) -> np.ndarray:
    """A Pillow image -> (H, W, channels) float64 in [0, 1], keeping 16-bit precision."""
    mode = image.mode
    if mode in ("I;16", "I;16B", "I;16L", "I"):
        data = np.asarray(image, dtype=np.float64)
        scale = 65535.0 if mode.startswith("I;16") or data.max(initial=0) > 255 else 255.0
        return np.clip(data / scale, 0.0, 1.0)[..., None]
    if mode == "F":
        return np.clip(np.asarray(image, dtype=np.float64), 0.0, 1.0)[..., None]
    if mode not in ("L", "LA", "RGB", "RGBA"):
        image = image.convert("RGBA" if "transparency" in image.info or "A" in mode else "RGB")
    data = np.asarray(image, dtype=np.float64) / 255.0
    return data[..., None] if data.ndim == 2 else data


def read_image(path, background=(1.0, 1.0, 1.0), keep_alpha: bool = False) -> np.ndarray:
    """An image file -> (H, W, 3) float32 in [0, 1]; alpha composited over `background`, or
    kept as (H, W, 4) straight RGBA with `keep_alpha` (an image without alpha stays RGB)."""
    from PIL import Image, UnidentifiedImageError

    file = Path(path)
    if not file.is_file():
        raise ImageError(f"target image {str(path)!r} does not exist")
    try:
        with Image.open(file) as image:
            image.load()
            data = _as_float(image)
    except UnidentifiedImageError:
        raise ImageError(f"{path}: not an image Pillow can read; give a PNG or JPEG file") from None
    except (OSError, SyntaxError, ValueError) as error:
        raise ImageError(f"{path}: cannot decode the image ({error})") from None
    if data.shape[0] * data.shape[1] < 4 or min(data.shape[:2]) < 2:
        raise ImageError(
            f"{path}: the image is {data.shape[1]}x{data.shape[0]} pixels; a target needs at "
            "least 2x2 (and should show the picture to fit)"
        )
    channels = data.shape[-1]
    if channels in (2, 4):  # composite the alpha channel over the background
        alpha = data[..., -1:]
        colour = data[..., :-1]
        if colour.shape[-1] == 1:
            colour = np.repeat(colour, 3, axis=-1)
        if keep_alpha:
            return np.concatenate([colour, alpha], axis=-1).astype(np.float32)
        data = colour * alpha + np.asarray(background, dtype=np.float64) * (1.0 - alpha)
    elif channels == 1:
        data = np.repeat(data, 3, axis=-1)
    return data.astype(np.float32)


def default_size(image_shape, max_width: int = MAX_DEFAULT_WIDTH) -> tuple[int, int]:
    """(width, height) to render at: the target's own size, capped at `max_width` wide."""
    height, width = image_shape[:2]
    if width <= max_width:
        return int(width), int(height)
    return max_width, max(1, round(height * max_width / width))


def resize(image: np.ndarray, size: tuple[int, int], name: str = "target") -> np.ndarray:
    """`image` (H, W, 3) resampled to `size` = (width, height) with a Lanczos filter; warns
    (AspectWarning) when that stretches it."""
    from PIL import Image

    width, height = size
    h, w = image.shape[:2]
    if (w, h) == (width, height):
        return image
    ratio = (w / h) / (width / height)
    if abs(ratio - 1.0) > ASPECT_TOLERANCE:
        warn_user(
            f"the {name} is {w}x{h} (aspect {w / h:.3f}) but the render size is "
            f"{width}x{height} (aspect {width / height:.3f}); it was stretched to fit. Pass "
            f"--size with the target's aspect (e.g. {width}x{round(width * h / w)}) to avoid it",
            AspectWarning,
        )
    channels = [
        np.asarray(
            Image.fromarray(image[..., c].astype(np.float32), mode="F").resize(
                (width, height), Image.Resampling.LANCZOS
            )
        )
        for c in range(image.shape[-1])
    ]
    return np.clip(np.stack(channels, axis=-1), 0.0, 1.0).astype(np.float32)


def load_target(path, size=None, background=(1.0, 1.0, 1.0), keep_alpha=False) -> np.ndarray:
    """Read `path` and resize it to `size` (width, height; default `default_size`)."""
    image = read_image(path, background, keep_alpha)
    return resize(image, tuple(size) if size else default_size(image.shape), "target")


def check_finite(image: np.ndarray, name: str = "target") -> np.ndarray:
    """`image` when every value is finite; else an ImageError before anything compiles (a
    NaN in the target makes every restart's loss NaN)."""
    bad = ~np.isfinite(image)
    if bad.any():
        where = np.argwhere(bad)[0]
        raise ImageError(
            f"the {name} holds {int(bad.sum())} NaN/Inf values (the first at row {where[0]}, "
            f"column {where[1]}); every restart's loss would be NaN. Replace them (e.g. "
            "np.nan_to_num(target)) before fitting"
        )
    return image


def to_uint8(image: np.ndarray) -> np.ndarray:
    array = np.nan_to_num(np.asarray(image, dtype=np.float64), nan=0.0, posinf=1.0, neginf=0.0)
    return np.round(np.clip(array, 0.0, 1.0) * 255.0).astype(np.uint8)


def save_png(path, image: np.ndarray) -> None:
    """Write an (H, W), (H, W, 3) or (H, W, 4) array in [0, 1] as an 8-bit PNG, atomically."""
    from PIL import Image

    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    Image.fromarray(to_uint8(image)).save(tmp, format="PNG")
    tmp.replace(path)


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    """Peak signal-to-noise ratio in dB of two images in [0, 1] (inf when identical)."""
    mse = float(np.mean((np.asarray(a, np.float64) - np.asarray(b, np.float64)) ** 2))
    return float("inf") if mse == 0 else float(10.0 * np.log10(1.0 / mse))
