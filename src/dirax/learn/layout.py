"""What each model of `dirax.learn` sees: a feature layout over one jittered evaluation.

Sits between the data (`sampling`) and the networks. One graph is evaluated per sample
(`JitteredRenderer`); its outputs are the feature channels. A layout names:

- `graph`     whose outputs are the channels (the program trace, or the program itself);
- `rgb`       the output indices of the program's colour (always among the channels);
- `aux`       the indices of hand-picked auxiliary features for RGBx (normal, depth, diffuse,
              specular where a program has them; none for a plane fractal such as mandelbrot,
              where RGBx is RGB, spec §12 B1);
- `whiten`    raw (…, C) -> model-ready channels, fitted on training data.

Every model also gets the two sub-pixel offsets of its sample as input channels (spec §2.1
[C], `include_noise_feature`). Colour is not whitened but mapped [0, 1] -> [-1, 1] (spec
§2.4 [C]); that is the whole of `IdentityWhitening`, the stand-in of the program's own RGB.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dirax.ir.graph import Graph

OFFSET_CHANNELS = 2


class IdentityWhitening:
    """Colour-like channels: [0, 1] -> [-1, 1], clamped to [-2, 2], NaN -> -1."""

    def fit(self, raw: np.ndarray) -> IdentityWhitening:
        return self

    def apply(self, raw: np.ndarray) -> np.ndarray:
        out = np.clip(2.0 * np.asarray(raw, np.float32) - 1.0, -2.0, 2.0)
        return np.nan_to_num(out, nan=-1.0, posinf=2.0, neginf=-2.0)

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {}


@dataclass
class FeatureLayout:
    """The channels one evaluation of `graph` gives, and which models read which."""

    graph: Graph
    kind: str  # "trace" or "program" (the stand-in: the program's own outputs)
    rgb: tuple[int, ...]
    aux: tuple[int, ...] = ()
    descriptions: tuple[str, ...] = ()
    whitening: Any = field(default_factory=IdentityWhitening)
    # the fingerprint data fitted to this layout must carry ("" : computed from the graph)
    layout_id: str = ""

    @property
    def channels(self) -> int:
        return len(self.graph.outputs)

    def model_channels(self, model: str) -> tuple[int, ...]:
        """The feature indices model "trace", "rgb" or "rgbx" reads (offsets come on top)."""
        if model == "trace":
            return tuple(range(self.channels))
        if model == "rgb":
            return self.rgb
        return (*self.rgb, *self.aux)

    def inputs(self, model: str) -> int:
        return len(self.model_channels(model)) + OFFSET_CHANNELS

    def fingerprint(self) -> str:
        """A hash of the channels (the graph's outputs, structurally) and of the RGB/aux picks:
        a checkpoint trained on another layout does not load."""
        if self.layout_id:
            return self.layout_id
        position = {n.id: i for i, n in enumerate(self.graph.nodes)}
        parts = [self.kind, f"rgb={self.rgb}", f"aux={self.aux}"]
        for n in self.graph.nodes:
            parts.append(f"{n.op.name}({','.join(str(position[s.id]) for s in n.src)}){n.arg!r}")
        parts.append("out=" + ",".join(str(position[o.id]) for o in self.graph.outputs))
        return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:16]

    def model_input(self, model: str, raw: np.ndarray, jitter: np.ndarray) -> np.ndarray:
        """(B, H, W, n) channels of `model` from raw features and the sample offsets: the
        trace model's whitened by `whitening`, the baselines' colour mapped to [-1, 1]."""
        picked = raw[..., list(self.model_channels(model))]
        whiten = self.whitening if model == "trace" else IdentityWhitening()
        return np.concatenate([whiten.apply(picked), jitter.astype(np.float32)], axis=-1)

    def colour(self, raw: np.ndarray) -> np.ndarray:
        """The program's RGB in [0, 1] from raw features."""
        return np.asarray(raw[..., list(self.rgb)], np.float32)


def program_layout(program) -> FeatureLayout:
    """The stand-in layout: the program's own outputs (its colour) as the only features."""
    graph = program.graph
    n = len(graph.outputs)
    return FeatureLayout(graph, "program", tuple(range(min(3, n))), descriptions=("r", "g", "b"))


def trace_layout(program, target: int | None = 200) -> tuple[FeatureLayout, Any]:
    """The layout of `dx.trace(program, target)`: every kept intermediate, the program's RGB
    first (`TraceLayout.outputs` channels); the whitening is fitted later (`fit_whitening`).
    Returns the layout and the TracedProgram."""
    from dirax.learn.features import trace

    traced = trace(program, target)
    outputs = traced.layout.outputs
    layout = FeatureLayout(
        traced.graph(),
        "trace",
        tuple(range(min(3, outputs))),
        descriptions=tuple(c.describe() for c in traced.channels),
        layout_id=traced.fingerprint,
    )
    return layout, traced
