"""`dx.trace(program)`: every kept intermediate of a program as per-pixel features (spec ch. 6).

Sits with the applications (`dirax.learn`), on the program API: it asks the compile path
for the program under the "trace_features" transform (`transforms.trace`) and renders it, by
row blocks when the whole trace would not fit in memory, then whitens it
(`learn.whiten`, fitted on training renders). The channels say where each feature comes from.

    tr = dx.trace(program)                 # TracedProgram; tr.channels, len(tr) == N
    raw = tr.render(128, 128, params, whiten=False)          # (H, W, N) float32, raw values
    tr.fit_whitening([raw, ...])           # statistics from training renders (or load_whitening)
    feats = tr.render(128, 128, params)    # (H, W, N) float32, whitened into [-2, 2]
    for row0, block in tr.render_blocks(1024, 1024, params): ...   # never the whole trace
"""

from __future__ import annotations

import os
from collections.abc import Iterator

import jax.numpy as jnp
import numpy as np

from dirax.analysis import stencil_radius
from dirax.compile import CompileOptions, compile_graph, lower_region
from dirax.dsl.params import resolve
from dirax.errors import check_seed
from dirax.ir.graph import Graph
from dirax.learn.whiten import Whitening, fit_whitening, load_whitening
from dirax.program import Program
from dirax.transforms.trace import (
    DEFAULT_TARGET,
    Channel,
    TraceFeaturesError,
    TraceLayout,
    TraceLayoutError,
    TraceOptions,
    trace_layout,
)


def default_max_bytes() -> int:
    """The render budget when none is given: a quarter of the machine's memory, at most 4 GiB."""
    try:
        memory = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # not a POSIX system: assume 16 GiB
        memory = 16 * 2**30
    return int(min(4 * 2**30, memory // 4))


class TracedProgram:
    """A program's trace: `render` gives (H, W, N) float32 features, `channels` their origin."""

    def __init__(self, program: Program, options: TraceOptions, whitening=None):
        self.program = program
        self.options = options
        self.name = f"{program.name}.trace"
        self.layout: TraceLayout = trace_layout(compile_graph(program), options)
        self.whitening: Whitening | None = None
        if whitening is not None:
            self.set_whitening(whitening)

    @property
    def channels(self) -> tuple[Channel, ...]:
        """Per channel: index, node id, op, role ("output" / "intermediate"), source line."""
        return self.layout.channels

    @property
    def fingerprint(self) -> str:
        """The layout's fingerprint (what a whitening file or a checkpoint must match)."""
        return self.layout.fingerprint

    def __len__(self) -> int:
        return len(self.layout)

    def compile_options(self) -> CompileOptions:
        return CompileOptions(transform="trace_features", trace_features=self.options)

    def graph(self) -> Graph:
        """The trace IR (what `dirax info --dump-after trace_features` prints)."""
        return compile_graph(self.program, options=self.compile_options())

    def bytes_needed(self, width, height) -> int:
        """The size of the whole (H, W, N) float32 trace."""
        return int(width) * int(height) * len(self) * 4

    def row_bytes(self, width: int) -> int:
        """The working set of one image row while a block renders: at most every node of the
        trace graph live at once per pixel, and the block's features (float32)."""
        return int(width) * 4 * (len(self.graph().nodes) + len(self))

    def _block_rows(self, width: int, height: int, max_bytes: int) -> int:
        row = self.row_bytes(width)
        rows = max_bytes // row
        if rows < 1:
            raise TraceFeaturesError(
                f"one row of the {len(self)}-channel trace at width {width} needs {row} bytes "
                f"with its working set, more than the budget of {max_bytes}: render a smaller "
                "width, or trace fewer channels (dx.trace(program, target=...))"
            )
        return int(min(rows, height))

    def _whitener(self, whiten):
        if whiten is None or whiten is False:
            return self.whitening if whiten is None else None
        if self.whitening is None:
            raise TraceFeaturesError(
                f"{self.name} has no whitening yet: fit one on raw training renders "
                "(tr.fit_whitening([tr.render(..., whiten=False), ...])) or load one "
                "(tr.load_whitening(path)), or render with whiten=False"
            )
        return self.whitening

    def render_blocks(
        self,
        width=None,
        height=None,
        params=None,
        *,
        shape=None,
        seed=0,
        whiten=None,
        max_bytes=None,
    ) -> Iterator[tuple[int, np.ndarray]]:
        """Yield (first row, (rows, W, N) float32 block) covering the image top to bottom,
        each block's working set (`row_bytes` per row) within `max_bytes` (default: a quarter
        of the memory, at most 4 GiB)."""
        dims = self.program.grid_dims(width, height, shape)
        if len(dims) != 2:
            raise TraceFeaturesError(f"{self.name}: traces render images (2 axes), got {dims}")
        w, h = dims
        budget = default_max_bytes() if max_bytes is None else int(max_bytes)
        rows = self._block_rows(w, h, budget)
        whitening = self._whitener(whiten)
        graph = self.graph()
        values = {
            k: jnp.asarray(v, dtype=jnp.float32)
            for k, v in resolve(self.program.params, params, self.program.name).items()
        }
        halo = stencil_radius(graph)[1]  # neighbour reads along y cross block edges
        seed = np.uint32(check_seed(seed))
        for r0 in range(0, h, rows):
            r1 = min(h, r0 + rows)
            a, z = max(0, r0 - halo), min(h, r1 + halo)
            fn = lower_region(graph, (w, z - a))
            block = np.asarray(fn(values, jnp.asarray([0, a], dtype=jnp.int32), seed))
            block = np.moveaxis(block[:, r0 - a : r1 - a], 0, -1)
            yield r0, block if whitening is None else whitening.apply(block, self.fingerprint)

    def render(
        self,
        width=None,
        height=None,
        params=None,
        *,
        shape=None,
        seed=0,
        whiten=None,
        max_bytes=None,
    ) -> np.ndarray:
        """(H, W, N) float32. `whiten` None: whitened if a whitening is fitted or loaded, raw
        otherwise; True: whitened (TraceFeaturesError without one); False: raw. Rendered by
        row blocks; TraceFeaturesError when the output alone exceeds `max_bytes`, saying how
        to reduce (a smaller size, fewer channels: `dx.trace(program, target=...)`, or
        `render_blocks`)."""
        w, h = self.program.grid_dims(width, height, shape)
        budget = default_max_bytes() if max_bytes is None else int(max_bytes)
        need = self.bytes_needed(w, h)
        if need > budget:
            raise TraceFeaturesError(
                f"the {len(self)}-channel trace of {self.program.name!r} at {w}x{h} takes "
                f"{need / 2**20:.1f} MiB, more than the budget of {budget / 2**20:.1f} MiB: "
                "render a smaller size, trace fewer channels (dx.trace(program, target=...)), "
                "raise max_bytes, or consume it block by block with render_blocks"
            )
        self._whitener(whiten)  # a missing whitening fails before any work
        out = np.empty((h, w, len(self)), dtype=np.float32)
        # the blocks get what the output leaves of the budget, and one row at least
        blocks_budget = max(budget - need, self.row_bytes(w))
        for r0, block in self.render_blocks(
            shape=(w, h), params=params, seed=seed, whiten=whiten, max_bytes=blocks_budget
        ):
            out[r0 : r0 + block.shape[0]] = block
        return out

    def set_whitening(self, whitening) -> Whitening:
        """Use `whitening` (a Whitening or the path of a saved one) for this layout."""
        if not isinstance(whitening, Whitening):
            whitening = load_whitening(whitening, self.fingerprint)
        whitening.check(self.fingerprint, len(self))
        self.whitening = whitening
        return whitening

    def fit_whitening(self, samples) -> Whitening:
        """Fit the §6.3.3 whitening on raw training renders; sets and returns it."""
        arrays = samples if isinstance(samples, list | tuple) else [samples]
        for a in arrays:
            if np.shape(a)[-1:] != (len(self),):
                raise TraceLayoutError(
                    f"fit_whitening takes raw renders of this trace, (..., {len(self)}); got "
                    f"shape {np.shape(a)}"
                )
        return self.set_whitening(fit_whitening(list(arrays), self.fingerprint))

    def load_whitening(self, path) -> Whitening:
        """Load a saved whitening; TraceLayoutError if it was fitted for another layout."""
        return self.set_whitening(load_whitening(path, self.fingerprint))

    def __repr__(self) -> str:
        return f"TracedProgram({self.program.name!r}, channels={len(self)})"


def trace(program, target=DEFAULT_TARGET, *, fill="final", whitening=None) -> TracedProgram:
    """The trace of `program`: every kept intermediate as a feature (spec ch. 6 §2).

    target: channels after uniform subsampling (about 200; None keeps the whole reduced
    trace); fill: "final" (unused loop iterations carry the final value, §6.5.6) or "zero"
    (untaken branches and finished iterations are 0, the §6.3.1 emulation); whitening: a
    `learn.whiten.Whitening` or the path of a saved one. TraceFeaturesError when the program
    has no intermediate values."""
    if not isinstance(program, Program):
        raise TraceFeaturesError(f"dx.trace takes a dirax program, got {type(program).__name__}")
    return TracedProgram(program, TraceOptions(target=target, fill=fill), whitening)
