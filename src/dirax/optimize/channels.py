"""How a program's output meets the target of a fit, whatever its shape.

Between the target images (`optimize.images`) and the loss (`optimize.loss`): `dirax render`
draws a scalar program grey, vec2 as red and green (blue 0), vec3 as RGB and vec4 as RGBA, so
`fit` compares each shape with the matching part of the target:

- scalar: the target's grey, its luma 0.299 R + 0.587 G + 0.114 B (as Pillow's "L" mode);
- vec2: the target's red and green channels (its blue is not compared);
- vec3: the RGB target;
- vec4, target with alpha: premultiplied RGBA, (r a, g a, b a, a) against the same of the
  target, so that the colour of transparent pixels, which nobody sees, does not count;
- vec4, target without alpha: the program's RGBA composited over the background,
  rgb a + background (1 - a), against the RGB target.

`ChannelMatch.compared` is jnp (inside the jitted step) and works on NumPy arrays as well;
`picture` turns a compared array into the RGB picture the fit's report shows.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax.numpy as jnp
import numpy as np

from dirax.errors import FitError

LUMA = (0.299, 0.587, 0.114)  # ITU-R 601, the weights of Pillow's convert("L")
WHITE = (1.0, 1.0, 1.0)
GREY_TOLERANCE = 1.0 / 512  # channels closer than half an 8-bit step: a grey picture


@dataclass(frozen=True)
class ChannelMatch:
    """What the loss compares for a program with `channels` outputs (0 = scalar): `kind` is
    "rgb", "grey", "rg", "rgba" (premultiplied) or "over" (composited); `target` is the
    target as compared; `note` is the line that tells the user, None for a plain RGB fit."""

    kind: str
    target: np.ndarray
    background: tuple[float, float, float] = WHITE
    note: str | None = None

    def compared(self, image):
        """The program's output image -> the (H, W, C) array compared with `target`."""
        if self.kind == "grey":
            return image[..., None]
        if self.kind == "rgba":
            return premultiplied(image)
        if self.kind == "over":
            return composited(image, self.background)
        return image

    def picture(self, compared) -> np.ndarray:
        """A compared (H, W, C) array as an (H, W, 3) RGB picture for the report."""
        compared = np.asarray(compared, dtype=np.float32)
        if self.kind == "grey":
            return np.repeat(compared, 3, axis=-1)
        if self.kind == "rg":
            return np.concatenate([compared, np.zeros_like(compared[..., :1])], axis=-1)
        if self.kind == "rgba":  # premultiplied colour over the background
            alpha = compared[..., 3:]
            background = np.asarray(self.background, dtype=np.float32)
            return compared[..., :3] + background * (1.0 - alpha)
        return compared


def premultiplied(rgba):
    """(r, g, b, a) -> (r a, g a, b a, a)."""
    alpha = rgba[..., 3:]
    return jnp.concatenate([rgba[..., :3] * alpha, alpha], axis=-1)


def composited(rgba, background=WHITE):
    """RGBA over an opaque background: rgb a + background (1 - a)."""
    alpha = rgba[..., 3:]
    return rgba[..., :3] * alpha + jnp.asarray(background, rgba.dtype) * (1.0 - alpha)


def luma(rgb: np.ndarray) -> np.ndarray:
    """(H, W, 3) -> (H, W) grey: 0.299 R + 0.587 G + 0.114 B."""
    return np.tensordot(np.asarray(rgb, np.float32), np.asarray(LUMA, np.float32), axes=1)


def match_channels(channels: int, target: np.ndarray, background=WHITE) -> ChannelMatch:
    """The ChannelMatch of a program with `channels` outputs (0 = scalar) and a target
    (H, W, 3), or (H, W, 4) straight RGBA when it has an alpha channel."""
    target = np.asarray(target, dtype=np.float32)
    rgb = target[..., :3]
    if target.shape[-1] == 4 and channels != 4:
        rgb = np.asarray(composited(target, background))
    if channels == 3:
        return ChannelMatch("rgb", rgb, background)
    if channels == 0:
        grey = bool(np.all(np.ptp(rgb, axis=-1) <= GREY_TOLERANCE))
        note = (
            None
            if grey
            else (
                "a scalar program: compared with the target's grey (luma 0.299 R + 0.587 G "
                "+ 0.114 B), as dirax render draws it grey"
            )
        )
        return ChannelMatch("grey", luma(rgb)[..., None], background, note)
    if channels == 2:
        note = (
            "a vec2 program: compared with the target's red and green channels (dirax render "
            "draws vec2 as red, green and blue 0); the target's blue is not compared"
        )
        return ChannelMatch("rg", rgb[..., :2], background, note)
    if channels == 4:
        if target.shape[-1] == 4:
            note = "a vec4 program: its RGBA compared with the target's, alpha included"
            return ChannelMatch("rgba", np.asarray(premultiplied(target)), background, note)
        note = (
            "a vec4 program and a target without alpha: the program's RGBA is composited over "
            f"a {_colour_name(background)} background, then compared with the target's RGB"
        )
        return ChannelMatch("over", rgb, background, note)
    raise FitError(
        f"fit compares a scalar, vec2, vec3 or vec4 program with an image; this one returns "
        f"{channels} values per pixel. Return a colour (dx.vec3) or a grey value"
    )


def _colour_name(background) -> str:
    return "white" if tuple(background) == WHITE else f"RGB {tuple(background)}"


__all__ = [
    "ChannelMatch",
    "LUMA",
    "composited",
    "luma",
    "match_channels",
    "premultiplied",
]
