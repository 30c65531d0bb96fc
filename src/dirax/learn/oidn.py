"""Intel Open Image Denoise, the production denoiser, beside the trace model (issue 20 item 5).

Sits beside the networks of `dirax.learn`: `learn_denoise` hands it the same 1-SPP test
inputs its models see and scores what comes back with `metrics.scores`. OIDN's pretrained
"RT" filter (weights bundled in the library that pip `pyoidn` ships: nothing is downloaded)
runs on the CPU; colour is LDR in [0, 1] (`hdr=False`), as the shaders' output is. Two
entries: RGB only, and RGB + albedo + normal where the program declares both
(`layout.declare_auxiliary`); OIDN prefilters those aux images itself (`clean_aux=False`:
they are 1-SPP renders too, as noisy as the colour).

The filter sees the whole input tile, margin included, as our networks do, and is scored on
the output tile. Without pyoidn the entries say so (`UNAVAILABLE`) and nothing fails.
"""

from __future__ import annotations

import numpy as np

from dirax.errors import LearnError
from dirax.learn.metrics import scores

UNAVAILABLE = (
    "Intel Open Image Denoise is not installed (pip install pyoidn, or dirax[learn]); "
    "its entries are left out"
)
QUALITY = "high"


def available() -> bool:
    try:
        import pyoidn  # noqa: F401
    except ImportError:
        return False
    return True


def version() -> str:
    import pyoidn

    return str(getattr(pyoidn.version, "oidn_version", "unknown"))


def _images(name: str, image, batch_shape: tuple[int, ...]) -> np.ndarray:
    array = np.asarray(image, np.float32)
    if array.ndim not in (3, 4) or array.shape[-1] != 3 or min(array.shape[-3:-1]) < 1:
        raise LearnError(
            f"OIDN takes {name} images of shape (H, W, 3) or (B, H, W, 3), got {array.shape}"
        )
    if batch_shape and array.shape != batch_shape:
        raise LearnError(
            f"OIDN's {name} must have the colour's shape {batch_shape}, got {array.shape}"
        )
    return np.nan_to_num(array, nan=0.0, posinf=1.0, neginf=0.0)


def denoise(colour, albedo=None, normal=None) -> np.ndarray:
    """OIDN's RT filter on (H, W, 3) or (B, H, W, 3) LDR colour in [0, 1], with optional
    albedo ([0, 1]) and normal ([-1, 1]) of the same shape (both or neither: the RT filter
    takes a normal only with an albedo). Returns float32 of the colour's shape.

    Raises LearnError on a bad shape or a lone normal, and LearnError(UNAVAILABLE) without
    pyoidn."""
    if not available():
        raise LearnError(UNAVAILABLE)
    import pyoidn

    rgb = np.clip(_images("colour", colour, ()), 0.0, 1.0)
    if normal is not None and albedo is None:
        raise LearnError("OIDN takes a normal image only together with an albedo image")
    aux = {
        "albedo": None if albedo is None else np.clip(_images("albedo", albedo, rgb.shape), 0, 1),
        "normal": None if normal is None else np.clip(_images("normal", normal, rgb.shape), -1, 1),
    }
    batch = rgb if rgb.ndim == 4 else rgb[None]
    out = np.empty_like(batch)
    for i in range(len(batch)):
        one = {
            k: None if v is None else np.ascontiguousarray(v.reshape(batch.shape)[i])
            for k, v in aux.items()
        }
        out[i] = pyoidn.denoise(np.ascontiguousarray(batch[i]), quality=QUALITY, **one)
    return out if rgb.ndim == 4 else out[0]


def entries(layout, raw: np.ndarray, reference: np.ndarray, margin: int) -> dict:
    """The `oidn` (RGB only) and, where the layout has albedo and normal, `oidn_aux` entries
    of a summary: scores against `reference` on the output tile (`margin` pixels in from
    each side of the raw (B, S+2M, S+2M, C) input tiles)."""
    if not available():
        return {"oidn": {"available": False, "note": UNAVAILABLE}}

    def crop(image: np.ndarray) -> np.ndarray:
        return image[:, margin:-margin, margin:-margin] if margin else image

    about = {"filter": "RT", "quality": QUALITY, "version": version()}
    colour = layout.colour(raw)
    out = {"oidn": {**scores(crop(denoise(colour)), reference), **about, "aux": []}}
    albedo, normal = layout.auxiliary_image(raw, "albedo"), layout.auxiliary_image(raw, "normal")
    if albedo is not None and normal is not None:
        estimate = crop(denoise(colour, albedo, normal))
        out["oidn_aux"] = {**scores(estimate, reference), **about, "aux": ["albedo", "normal"]}
    return out
