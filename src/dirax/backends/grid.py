"""Sampling grids and tiles: where a program is evaluated. Shared by every array backend.

A grid has `shape[a]` samples along sampling axis `a`; sample index i sits at coordinate
i + 0.5 (pixel centres, in pixel units; for images y grows downwards). Arrays are laid out
with the *last* axis first, so an image program over ("x", "y") gives arrays of shape (H, W).

Large grids are cut into tiles so memory stays bounded. A tile is evaluated on itself plus a
halo as wide as the graph's stencil radius, so neighbour reads inside the tile are exact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Grid:
    """`shape` samples per axis (axis order), starting at integer index `origin` per axis."""

    shape: tuple[int, ...]
    origin: tuple[int, ...] = ()  # left out: index 0 on every axis

    def __post_init__(self):
        if not self.origin:
            object.__setattr__(self, "origin", (0,) * len(self.shape))

    @property
    def array_shape(self) -> tuple[int, ...]:
        return tuple(reversed(self.shape))

    @property
    def size(self) -> int:
        return math.prod(self.shape)

    def extended(self, pad: tuple[int, ...]) -> Grid:
        return Grid(
            tuple(n + 2 * p for n, p in zip(self.shape, pad, strict=True)),
            tuple(o - p for o, p in zip(self.origin, pad, strict=True)),
        )

    def dim(self, axis: int) -> int:
        """The array dimension that holds sampling axis `axis`."""
        return len(self.shape) - 1 - axis


def plan_tile_shape(shape: tuple[int, ...], max_samples: int) -> tuple[int, ...]:
    """Halve the longest side until a tile holds at most `max_samples` samples."""
    tile = list(shape)
    while math.prod(tile) > max_samples and max(tile) > 1:
        longest = tile.index(max(tile))
        tile[longest] = (tile[longest] + 1) // 2
    return tuple(tile)


def tiles(region: Grid, tile_shape: tuple[int, ...]) -> list[Grid]:
    """Tiles of at most `tile_shape` covering `region` exactly, in row-major order."""
    ranges = []
    for n, t, o in zip(region.shape, tile_shape, region.origin, strict=True):
        ranges.append([(o + s, min(t, n - s)) for s in range(0, n, t)])
    out: list[Grid] = []
    for combo in np.ndindex(*[len(r) for r in ranges]):
        picks = [ranges[a][i] for a, i in enumerate(combo)]
        out.append(Grid(tuple(p[1] for p in picks), tuple(p[0] for p in picks)))
    return out


def window(field: np.ndarray, grid: Grid, region: Grid) -> np.ndarray:
    """The part of `field` (laid out over `grid`) that covers `region`, zero outside `grid`."""
    out = np.zeros(region.array_shape, dtype=field.dtype)
    src, dst = [], []
    for axis in reversed(range(len(grid.shape))):  # array dims run over axes in reverse
        lo = max(region.origin[axis], grid.origin[axis])
        hi = min(region.origin[axis] + region.shape[axis], grid.origin[axis] + grid.shape[axis])
        if hi <= lo:
            return out
        src.append(slice(lo - grid.origin[axis], hi - grid.origin[axis]))
        dst.append(slice(lo - region.origin[axis], hi - region.origin[axis]))
    out[tuple(dst)] = field[tuple(src)]
    return out


def crop(field: np.ndarray, region: Grid, inner: Grid) -> np.ndarray:
    """The part of `field` (over `region`) that covers `inner`, which must lie inside `region`."""
    index = []
    for axis in reversed(range(len(region.shape))):
        start = inner.origin[axis] - region.origin[axis]
        index.append(slice(start, start + inner.shape[axis]))
    return field[tuple(index)]
