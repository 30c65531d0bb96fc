"""Random variables on Dirac parameters (dissertation §3.3): jitter that samples hidden jumps.

Some discontinuities never fall between two grid samples: two overlapping rings pick the same
front ring over the whole overlap, so their depth comparison never flips and no gradient can
fix a wrong interlocking. `with_random_variables(program)` returns a new program in which
every Dirac parameter component theta_i (one that a discontinuity depends on) is replaced, at
every sample, by

    theta_i(sample) = theta_i + s_i * range_i * (U_i(sample) - 1/2),   U_i ~ U[0, 1),

with one learnable scale s_i per component, declared as a new parameter `<name>__scale` (same
shape as the parameter). range_i is the parameter's scale (`param_scale`: its declared
`dx.param(scale=)`, else the declared hi - lo). The substitution is an IR pass
(`dirax.transforms.random_variables`) that `Program.derive` applies to the program's trace.
Because the noise varies per sample, it also counts as a sampling dimension for Aδ (neighbour
values differ), so the rules stay unchanged; gradients flow to the scales like to any
parameter. The noise is a fixed function of (sample, stream, seed): pass a new `seed` per
iteration to redraw it, the same seed to reproduce it. Set every scale to 0 to render the
clean program.

Parameters a ray-marching loop (`dx.raymarch`) depends on never get noise (§3.3.1): its
gradient rule assumes that the two samples of a half kernel see the same surface, a tangent ray
or a crease, at nearby 3D points; per-sample jitter of the camera or the geometry would put
neighbouring samples on different surfaces far apart and break that assumption. They are
excluded automatically (`dirax.raymarching.loop_params`), besides any named in `exclude`.
"""

from __future__ import annotations

import math

from dirax.analysis import dirac_params
from dirax.dsl.functions import RESERVED_STREAMS
from dirax.dsl.params import param
from dirax.errors import ParamError
from dirax.program import Program
from dirax.transforms.random_variables import SCALE_SUFFIX, Jittered, RandomVariables

FIRST_STREAM = RESERVED_STREAMS  # random streams of the jitter, clear of the program's own


def _span(lo: float, hi: float) -> float:
    return hi - lo if math.isfinite(hi - lo) and hi > lo else 1.0


def param_scale(program: Program, name: str, lo: float, hi: float) -> float:
    """The natural scale of a parameter component: the `scale` its declaration gives (in
    `program.param_scales`; e.g. 200 px for a ring centre whose range spans the whole image),
    else the width of its declared range hi - lo (1 when unbounded)."""
    scales = program.param_scales
    return float(scales[name]) if name in scales else _span(lo, hi)


def with_random_variables(program: Program, scale: float = 1.0, exclude=(), max_scale=10.0):
    """A copy of `program` whose Dirac parameters jitter per sample with learnable scales.

    `scale` is the initial (default) value of every `<name>__scale`; `exclude` names parameters
    that must not be perturbed (e.g. those a ray-marching loop depends on). The copy is
    `program.derive(random_variables=...)`: the same trace, with the jitter pass on top.
    """
    names = {p.name for p in program.params}
    unknown = [e for e in exclude if e not in names]
    if unknown:
        raise ParamError(f"exclude names no parameter of {program.name!r}: {unknown}")
    if not 0 <= scale <= max_scale:
        raise ParamError(f"the initial noise scale must be in [0, {max_scale}], got {scale}")
    from dirax.raymarching import loop_params  # on top of the pipeline, like this module

    dirac = dirac_params(program.graph)
    exclude = set(exclude) | loop_params(program.graph)
    components, scales, stream = [], [], FIRST_STREAM
    for spec in program.params:
        noisy = [i for i in range(spec.size) if (spec.name, i) in dirac]
        if spec.name in exclude or not noisy:
            continue
        for i in noisy:  # one stream per component, in declaration order
            span = param_scale(program, spec.name, spec.lo[i], spec.hi[i])
            components.append(Jittered(spec.name, i, span, stream))
            stream += 1
        init = (scale,) * spec.size if spec.is_vector else scale
        scales.append(param(init, lo=0.0, hi=max_scale).named(spec.name + SCALE_SUFFIX))
    step = RandomVariables(tuple(components), tuple(scales))
    return program.derive(random_variables=step)


def clean_params(params: dict) -> dict:
    """The parameters without their noise scales (to render or export the fitted program)."""
    return {k: v for k, v in params.items() if not k.endswith(SCALE_SUFFIX)}
