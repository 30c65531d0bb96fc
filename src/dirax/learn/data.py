"""Training data made on the fly from the program (spec §5 "on-the-fly training", §6, §12 B1).

Sits on `sampling` and `features`. A `Dataset` holds fixed cameras (parameter draws and tile
origins) for the train, validation and test splits and their references (`spp` jittered
samples per pixel, computed once); inputs are drawn again at every use, 1 sample per pixel at
fresh Gaussian offsets, so no two training steps see the same noise while the targets stay
fixed. Every draw comes from `numpy.random.default_rng([seed, stream, ...])`: the same seed
gives the same cameras, references and batches.

Cameras: each parameter uniform over its declared range (`dx.param(lo=, hi=)`: for mandelbrot
the centre, the log zoom and the time), the tile anywhere in the program's frame. Tiles whose
reference is nearly constant (variance < 1e-4) are kept for at most 5 % of a split, as the
chapter's tile sampler does (spec §6 step 5); the rest are drawn again.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dirax.learn.layout import FeatureLayout
from dirax.learn.network import MARGIN
from dirax.learn.sampling import INPUT_SIGMA, Camera, renderer

CONSTANT_VARIANCE = 1e-4
CONSTANT_SHARE = 0.05
STREAM_CAMERAS, STREAM_REFERENCE, STREAM_BATCH, STREAM_JITTER, STREAM_VALID = range(5)
MAX_DRAWS = 50  # candidate cameras per kept one before giving up on variety


@dataclass
class Split:
    cameras: list[Camera]
    reference: np.ndarray  # (n, S, S, 3) in [0, 1]


def sample_camera(program, rng: np.random.Generator, size: tuple[int, int]) -> Camera:
    """One draw of every parameter (uniform over its range) and of the tile's origin."""
    params = {
        p.name: np.array([rng.uniform(lo, hi) for lo, hi in zip(p.lo, p.hi, strict=True)])
        for p in program.params
    }
    w0, h0 = program.default_size
    origin = (rng.uniform(0, max(0, w0 - size[0])), rng.uniform(0, max(0, h0 - size[1])))
    return Camera(params, (float(np.floor(origin[0])), float(np.floor(origin[1]))))


class TileSource:
    """Cameras, references and jittered feature tiles of one program at one tile size."""

    def __init__(self, program, layout: FeatureLayout, size: int, spp: int, seed: int):
        self.program, self.layout, self.size, self.spp, self.seed = program, layout, size, spp, seed
        self.colour = renderer(program.graph, size, size)
        self.features = renderer(layout.graph, size + 2 * MARGIN, size + 2 * MARGIN)

    def rng(self, *stream: int) -> np.random.Generator:
        return np.random.default_rng([self.seed, *stream])

    def split(self, count: int, index: int) -> Split:
        """`count` cameras with their references; `index` keeps the splits' draws apart."""
        rng, ref_rng = self.rng(STREAM_CAMERAS, index), self.rng(STREAM_REFERENCE, index)
        cameras: list[Camera] = []
        constant_left = int(np.floor(CONSTANT_SHARE * count))
        for _ in range(count * MAX_DRAWS):
            if len(cameras) == count:
                break
            camera = sample_camera(self.program, rng, (self.size, self.size))
            preview = self.colour.render([camera], np.zeros((1, self.size, self.size, 2)))
            if np.var(preview[..., :3]) < CONSTANT_VARIANCE:
                if constant_left == 0:
                    continue
                constant_left -= 1
            cameras.append(camera)
        while len(cameras) < count:  # a program that is nearly constant everywhere
            cameras.append(sample_camera(self.program, rng, (self.size, self.size)))
        return Split(cameras, self.reference(cameras, ref_rng))

    def reference(self, cameras: list[Camera], rng: np.random.Generator) -> np.ndarray:
        """The targets of `cameras`: the program's colour at `spp` samples per pixel."""
        reference = self.colour.supersampled(cameras, self.spp, rng)[..., :3]
        return np.clip(reference, 0.0, 1.0)

    def feature_tiles(self, cameras: list[Camera], rng: np.random.Generator):
        """Raw features (B, S+2M, S+2M, C) at 1 SPP and the offsets drawn (B, S+2M, S+2M, 2).

        The feature tile extends MARGIN pixels past the output tile on every side."""
        side = self.size + 2 * MARGIN
        jitter = INPUT_SIGMA * rng.standard_normal((len(cameras), side, side, 2))
        moved = [Camera(c.params, (c.origin[0] - MARGIN, c.origin[1] - MARGIN)) for c in cameras]
        return self.features.render(moved, jitter), jitter.astype(np.float32)

    def batch(self, split: Split, step: int, batch_size: int):
        """Step `step`'s batch: tile indices, raw features, offsets, references."""
        pick = self.rng(STREAM_BATCH, step).integers(0, len(split.cameras), batch_size)
        cameras = [split.cameras[i] for i in pick]
        raw, jitter = self.feature_tiles(cameras, self.rng(STREAM_JITTER, step))
        return raw, jitter, split.reference[pick]

    def fixed_inputs(self, split: Split, index: int):
        """The split's inputs at one fixed draw of offsets (validation and test)."""
        return self.feature_tiles(split.cameras, self.rng(STREAM_VALID, index))
