"""What each model of `dirax.learn` sees: a feature layout over one jittered evaluation.

Sits between the data (`sampling`) and the networks. One graph is evaluated per sample
(`JitteredRenderer`); its outputs are the feature channels. A layout names:

- `graph`     whose outputs are the channels (the program trace, or the program itself);
- `rgb`       the output indices of the program's colour (always among the channels);
- `aux`       the indices of hand-picked auxiliary features for RGBx (normal, depth, diffuse,
              specular where a program has them; none for a plane fractal such as mandelbrot,
              where RGBx is RGB, spec §12 B1);
- `whiten`    raw (…, C) -> model-ready channels, fitted on training data.

A program declares its auxiliary features with `declare_auxiliary(program, normal=(P, (0, 1,
2)), depth=(P, (3,)), albedo=(Q, (0, 1, 2)))`: each names a program over the same parameters
and axes (P, Q) and which of its outputs hold the feature, since a program returns at most 4
channels. The layout's graph is then the feature graph and those outputs merged into one
(`with_auxiliary`: shared nodes are one node, so the aux programs cost only what they add), the
aux channels after the trace's. Aux features have fixed ranges (`AUXILIARY_RANGES`: normal in
[-1, 1], depth, albedo, diffuse, specular in [0, 1]) mapped onto [-1, 1] like the colour; the
trace model never reads them (it reads the trace channels, a superset of what the program
computes, and the comparison is the trace against hand-picked features).

Every model also gets the two sub-pixel offsets of its sample as input channels (spec §2.1
[C], `include_noise_feature`). Colour is not whitened but mapped [0, 1] -> [-1, 1] (spec
§2.4 [C]); that is the whole of `IdentityWhitening`, the stand-in of the program's own RGB.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dirax.errors import LearnError
from dirax.ir.graph import Graph, copy_into
from dirax.ir.node import GraphBuilder
from dirax.ir.regions import without_loops
from dirax.ir.verify import verify

OFFSET_CHANNELS = 2
# the features RGBx may take (spec §3.2) and the range each is declared in
AUXILIARY_RANGES = {
    "normal": (-1.0, 1.0),
    "depth": (0.0, 1.0),
    "albedo": (0.0, 1.0),
    "diffuse": (0.0, 1.0),
    "specular": (0.0, 1.0),
}
AUXILIARY_WIDTHS = {"normal": 3, "depth": 1, "albedo": 3, "diffuse": 3, "specular": 3}


def to_unit_range(raw: np.ndarray, lo: float = 0.0, hi: float = 1.0) -> np.ndarray:
    """[lo, hi] -> [-1, 1], clamped to [-2, 2], NaN -> -1 (the low end, as `whiten`)."""
    out = np.clip((np.asarray(raw, np.float32) - lo) * (2.0 / (hi - lo)) - 1.0, -2.0, 2.0)
    return np.nan_to_num(out, nan=-1.0, posinf=2.0, neginf=-2.0)


class IdentityWhitening:
    """Colour-like channels: [0, 1] -> [-1, 1], clamped to [-2, 2], NaN -> -1."""

    def fit(self, raw: np.ndarray) -> IdentityWhitening:
        return self

    def apply(self, raw: np.ndarray) -> np.ndarray:
        return to_unit_range(raw)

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
    # name -> output indices of each declared auxiliary feature (their union is `aux`)
    auxiliary: dict[str, tuple[int, ...]] = field(default_factory=dict)

    @property
    def channels(self) -> int:
        return len(self.graph.outputs)

    @property
    def feature_channels(self) -> int:
        """The channels before the auxiliary ones: what the trace model reads and the
        whitening is fitted on."""
        return self.channels - len(self.aux)

    def features(self, raw: np.ndarray) -> np.ndarray:
        """The feature channels of raw (…, C) outputs (the trace without the aux features)."""
        return raw[..., : self.feature_channels]

    def model_channels(self, model: str) -> tuple[int, ...]:
        """The feature indices model "trace", "rgb" or "rgbx" reads (offsets come on top)."""
        if model == "trace":
            return tuple(range(self.feature_channels))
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
        return np.concatenate(
            [self.whitened(raw)[..., list(self.model_channels(model))], jitter.astype(np.float32)],
            axis=-1,
        )

    def whitened(self, raw: np.ndarray) -> np.ndarray:
        """Every channel model-ready: the fitted whitening, except the colour, which every
        model sees the same way, [0, 1] -> [-1, 1] (spec §2.4 [C]: "RGB output channels are
        not normalized"). Whitened by its percentiles the colour would shrink to about
        [-0.2, 0.2] in the trace model only, and that model would start from a fifth of the
        colour signal the baselines get."""
        out = np.empty(raw.shape, np.float32)
        out[..., : self.feature_channels] = self.whitening.apply(self.features(raw))
        rgb = list(self.rgb)
        out[..., rgb] = to_unit_range(raw[..., rgb])
        for name, index in self.auxiliary.items():
            out[..., list(index)] = to_unit_range(raw[..., list(index)], *AUXILIARY_RANGES[name])
        return out

    def auxiliary_image(self, raw: np.ndarray, name: str) -> np.ndarray | None:
        """Raw aux feature `name` (…, width) from raw outputs, None where not declared."""
        index = self.auxiliary.get(name)
        return None if index is None else np.asarray(raw[..., list(index)], np.float32)

    def colour(self, raw: np.ndarray) -> np.ndarray:
        """The program's RGB in [0, 1] from raw features."""
        return np.asarray(raw[..., list(self.rgb)], np.float32)


@dataclass(frozen=True)
class Auxiliary:
    """One declared auxiliary feature: outputs `outputs` of `program` hold feature `name`."""

    name: str
    program: Any
    outputs: tuple[int, ...]


_DECLARED: dict[int, tuple[Any, tuple[Auxiliary, ...]]] = {}


def declare_auxiliary(program, **features) -> None:
    """Declare `program`'s hand-picked auxiliary features for RGBx and for OIDN:
    `name=(aux_program, outputs)`, name one of AUXILIARY_RANGES, aux_program a `dx.Program`
    over the same parameters and axes, `outputs` the indices of its outputs that hold the
    feature (3 for normal / albedo / diffuse / specular, 1 for depth). A later declaration
    for the same program replaces the earlier one. Raises LearnError on a bad declaration."""
    declared = tuple(_checked_feature(program, name, value) for name, value in features.items())
    _DECLARED[id(program)] = (program, declared)


def _checked_feature(program, name: str, value) -> Auxiliary:
    where = f"auxiliary feature {name!r} of program {program.name!r}"
    if name not in AUXILIARY_RANGES:
        known = ", ".join(AUXILIARY_RANGES)
        raise LearnError(f"{where}: unknown feature; RGBx takes {known}")
    if not (isinstance(value, tuple) and len(value) == 2):
        raise LearnError(f"{where}: give (program, output indices), e.g. (aux, (0, 1, 2))")
    aux, outputs = value[0], tuple(value[1])
    if [(q.name, q.size) for q in aux.params] != [(q.name, q.size) for q in program.params]:
        raise LearnError(f"{where}: {aux.name!r} must take the same parameters as the program")
    if tuple(aux.axes) != tuple(program.axes):
        raise LearnError(f"{where}: {aux.name!r} must have the program's axes {program.axes}")
    count = len(aux.graph.outputs)
    if len(outputs) != AUXILIARY_WIDTHS[name] or not all(0 <= i < count for i in outputs):
        raise LearnError(
            f"{where}: needs {AUXILIARY_WIDTHS[name]} output indices of {aux.name!r} (it has "
            f"{count} outputs), got {outputs}"
        )
    return Auxiliary(name, aux, outputs)


def declared_auxiliary(program) -> tuple[Auxiliary, ...]:
    """The auxiliary features declared for `program` (none for a program derived from it)."""
    hit = _DECLARED.get(id(program))
    return hit[1] if hit is not None and hit[0] is program else ()


def with_auxiliary(graph: Graph, features) -> tuple[Graph, dict[str, tuple[int, ...]]]:
    """`graph` with the outputs of each auxiliary feature appended (one graph: shared nodes
    merge as the builder hash-conses them), and name -> the new outputs' indices. Forward
    only: no loop records (the feature renderer never differentiates)."""
    if not features:
        return graph, {}
    b = GraphBuilder()
    new = copy_into(b, graph)
    outputs = [new[o.id] for o in graph.outputs]
    names = list(graph.output_names)
    index: dict[str, tuple[int, ...]] = {}
    for feature in features:
        aux_graph = feature.program.graph
        copied = copy_into(b, aux_graph)
        start = len(outputs)
        outputs += [copied[aux_graph.outputs[i].id] for i in feature.outputs]
        names += [f"{feature.name}{k}" for k in range(len(feature.outputs))]
        index[feature.name] = tuple(range(start, len(outputs)))
    merged = Graph(
        f"{graph.name}+aux",
        tuple(outputs),
        graph.axes,
        graph.params,
        tuple(names),
        inputs=graph.inputs,
        record=without_loops(graph.record),
    )
    return verify(merged), index


def _layout(program, graph: Graph, kind: str, rgb, descriptions, layout_id="") -> FeatureLayout:
    """A layout over `graph` plus the program's declared auxiliary features."""
    merged, auxiliary = with_auxiliary(graph, declared_auxiliary(program))
    aux = tuple(i for index in auxiliary.values() for i in index)
    names = tuple(f"aux {name}[{k}]" for name, idx in auxiliary.items() for k in range(len(idx)))
    return FeatureLayout(
        merged,
        kind,
        tuple(rgb),
        aux,
        tuple(descriptions) + names,
        layout_id=layout_id,
        auxiliary=auxiliary,
    )


def program_layout(program) -> FeatureLayout:
    """The stand-in layout: the program's own outputs (its colour) as the only features."""
    graph = program.graph
    n = len(graph.outputs)
    return _layout(program, graph, "program", range(min(3, n)), ("r", "g", "b"))


def trace_layout(program, target: int | None = 200) -> tuple[FeatureLayout, Any]:
    """The layout of `dx.trace(program, target)`: every kept intermediate, the program's RGB
    first (`TraceLayout.outputs` channels), then the declared auxiliary features; the
    whitening is fitted later on the trace channels (`fit_whitening`). Returns the layout
    and the TracedProgram."""
    from dirax.learn.features import trace

    traced = trace(program, target)
    outputs = traced.layout.outputs
    descriptions = tuple(c.describe() for c in traced.channels)
    layout = _layout(
        program, traced.graph(), "trace", range(min(3, outputs)), descriptions, traced.fingerprint
    )
    return layout, traced
