"""`dx.trace(program)`: every kept intermediate of a program as per-pixel features (spec ch. 6).

Sits on top of the pipeline beside `program.py` and `smoothing.py`: it asks the compile path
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

import numpy as np

from dirax.compile import CompileOptions, compile_graph
from dirax.program import Program
from dirax.transforms.trace import Channel, TraceLayout, TraceOptions

# the render budget when none is given: a quarter of the machine's memory, at most 4 GiB
DEFAULT_MAX_BYTES = 4 * 2**30


class TracedProgram:
    """A program's trace: `render` gives (H, W, N) float32 features, `channels` their origin."""

    def __init__(self, program: Program, options: TraceOptions, whitening=None):
        self.program = program
        self.options = options
        self.whitening = whitening
        self.layout: TraceLayout = ...  # trace_layout of the program's graph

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

    def graph(self):
        """The trace IR (what `dirax info --dump-after trace_features` prints)."""
        return compile_graph(self.program, options=self.compile_options())

    def bytes_needed(self, width, height) -> int:
        """The size of the whole (H, W, N) float32 trace."""
        return int(width) * int(height) * len(self) * 4

    def render_blocks(self, width=None, height=None, params=None, *, shape=None, seed=0,
                      whiten=None, max_bytes=None):
        """Yield (first row, (rows, W, N) float32 block) covering the image top to bottom,
        each block at most `max_bytes` (default DEFAULT_MAX_BYTES) of features."""
        raise NotImplementedError

    def render(self, width=None, height=None, params=None, *, shape=None, seed=0, whiten=None,
               max_bytes=None) -> np.ndarray:
        """(H, W, N) float32. `whiten` None: whitened if a whitening is fitted or loaded, raw
        otherwise; True: whitened (TraceFeaturesError without one); False: raw. Rendered by
        row blocks; TraceFeaturesError when the output alone exceeds `max_bytes`, saying how
        to reduce (a smaller size, fewer channels: `dx.trace(program, target=...)`, or
        `render_blocks`)."""
        raise NotImplementedError

    def fit_whitening(self, samples):
        """Fit the §6.3.3 whitening on raw training renders; sets and returns it."""
        raise NotImplementedError

    def load_whitening(self, path):
        """Load a saved whitening; TraceLayoutError if it was fitted for another layout."""
        raise NotImplementedError


def trace(program, target=200, *, fill="final", whitening=None) -> TracedProgram:
    """The trace of `program`: every kept intermediate as a feature (spec ch. 6 §2).

    target: channels after uniform subsampling (about 200; None keeps the whole reduced
    trace); fill: "final" (unused loop iterations carry the final value, §6.5.6) or "zero"
    (untaken branches and finished iterations are 0, the §6.3.1 emulation); whitening: a
    `learn.whiten.Whitening` or the path of a saved one. TraceFeaturesError when the program
    has no intermediate values."""
    raise NotImplementedError
