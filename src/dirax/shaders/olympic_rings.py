"""The `olympic_rings` shader: ten depth-composited rings, 80 parameters. The demo program.

A built-in program on top of the pipeline. Each ring is drawn where dist < r, dist > r * ratio
and its depth Z = (x - cx) * tilt exceeds the depth accumulated so far (a z-buffer that keeps
the largest Z), so rings that are tilted the opposite way interlock: each one passes over its
neighbour at one crossing and under it at the other. The Python loop unrolls at trace time,
giving a long chain of `select`s whose conditions depend on every position, radius, ratio and
tilt (Dirac parameters) but not on the colours.

Each ring's compositing step is a removable component `ring{i}` (`dx.eliminate_if_unused`),
so after a fit `dirax.optimize.prune` can drop the rings that do not show.
`make_rings_program` builds the shader for any ring layout (`olympic_rings_5` uses it too).

The default draws the five-ring logo at 960x640 (blue, black, red on top; yellow, green below;
top rings tilted +, bottom rings tilted -, so every link alternates over/under). Rings 5 to 9
start just outside the image, invisible, with ranges that let an optimizer pull them in.
"""

from __future__ import annotations

import dirax as dx

N_RINGS = 10
CENTER_SCALE = 200.0  # a centre's natural scale (px): the fit normalises and jitters by it
MARGIN = 200.0  # centres may go this far outside the frame (to hide a ring)
SIZE = (960, 640)

# centre, outer radius, inner/outer ratio, tilt, colour
LOGO = [
    ((260.0, 275.0), 100.0, 0.8, 0.1, (0.0, 0.506, 0.784)),  # blue
    ((480.0, 275.0), 100.0, 0.8, 0.1, (0.0, 0.0, 0.0)),  # black
    ((700.0, 275.0), 100.0, 0.8, 0.1, (0.933, 0.2, 0.306)),  # red
    ((370.0, 365.0), 100.0, 0.8, -0.1, (0.988, 0.694, 0.192)),  # yellow
    ((590.0, 365.0), 100.0, 0.8, -0.1, (0.0, 0.651, 0.318)),  # green
]
# off-image rings: right of or left of the 960x640 frame, farther than their radius
HIDDEN = [
    ((-100.0, 120.0), 60.0, 0.8, 0.0, (0.55, 0.3, 0.7)),
    ((-100.0, 520.0), 60.0, 0.8, 0.0, (0.9, 0.5, 0.1)),
    ((1060.0, 120.0), 60.0, 0.8, 0.0, (0.2, 0.7, 0.8)),
    ((1060.0, 520.0), 60.0, 0.8, 0.0, (0.6, 0.6, 0.6)),
    ((480.0, -100.0), 60.0, 0.8, 0.0, (0.8, 0.2, 0.5)),
]


def _declarations(layout) -> dict:
    init = init_ranges(len(layout))
    params = {}
    for i, (center, radius, ratio, tilt, color) in enumerate(layout):
        lo = (-MARGIN, -MARGIN)
        hi = (SIZE[0] + MARGIN, SIZE[1] + MARGIN)
        params[f"ring{i}_center"] = dx.param(center, lo=lo, hi=hi, scale=CENTER_SCALE)
        params[f"ring{i}_radius"] = dx.param(radius, lo=5.0, hi=200.0)
        params[f"ring{i}_ratio"] = dx.param(ratio, lo=0.0, hi=1.0)
        params[f"ring{i}_tilt"] = dx.param(tilt, lo=-1.0, hi=1.0)
        params[f"ring{i}_color"] = dx.param(color, lo=0.0, hi=1.0)
    return {name: decl.hinted(init=init[name]) for name, decl in params.items()}


def init_ranges(n_rings: int, size=SIZE) -> dict:
    """Where an optimizer draws random starts (§11.4): centres uniform in the middle 60% of the
    image, outer radius in [60, 160] (the logo's rings have radius 100 at 960x640), ratio in
    [0.4, 0.9], tilt in [-1, 1], colour in [0, 1]^3. name -> (lo, hi), tuples for vectors."""
    w, h = size
    ranges: dict[str, tuple[float, float] | tuple[tuple[float, ...], tuple[float, ...]]] = {}
    for i in range(n_rings):
        ranges[f"ring{i}_center"] = ((0.2 * w, 0.2 * h), (0.8 * w, 0.8 * h))
        ranges[f"ring{i}_radius"] = (60.0, 160.0)
        ranges[f"ring{i}_ratio"] = (0.4, 0.9)
        ranges[f"ring{i}_tilt"] = (-1.0, 1.0)
        ranges[f"ring{i}_color"] = ((0.0, 0.0, 0.0), (1.0, 1.0, 1.0))
    return ranges


def composite_rings(x, y, p, n_rings: int):
    """Rings 0..n_rings-1 composited over white by depth; each step is component `ring{i}`."""
    color = dx.vec3(1.0)
    z_acc = -1e4
    for i in range(n_rings):
        center = getattr(p, f"ring{i}_center")
        radius = getattr(p, f"ring{i}_radius")
        dist = dx.length(dx.vec2(x, y) - center)
        z = (x - center.x) * getattr(p, f"ring{i}_tilt")
        inner = radius * getattr(p, f"ring{i}_ratio")
        drawn = (dist < radius) & (dist > inner) & (z > z_acc)
        new_color = dx.select(drawn, getattr(p, f"ring{i}_color"), color)
        new_z = dx.select(drawn, z, z_acc)
        color, z_acc = dx.eliminate_if_unused(f"ring{i}", (new_color, new_z), (color, z_acc))
    return color


def make_rings_program(layout, name: str, doc: str) -> dx.Program:
    """A rings shader with one ring per `layout` entry (centre, radius, ratio, tilt, colour)
    as defaults, laid out for 960x640, declaring where random starts are drawn (`init_ranges`)
    and the centres' scale."""
    n_rings = len(layout)

    def rings(x, y, p):
        return composite_rings(x, y, p, n_rings)

    rings.__doc__ = doc
    declarations = _declarations(layout)
    return dx.program(params=declarations, axes=("x", "y"), name=name, size=SIZE)(rings)


olympic_rings = make_rings_program(
    LOGO + HIDDEN,
    "olympic_rings",
    """Ten interlocking rings on white, composited by depth; the default is the Olympic logo.

    Ring i has parameters ring{i}_center (vec2, pixels), ring{i}_radius (outer radius),
    ring{i}_ratio (inner/outer radius in [0, 1]), ring{i}_tilt (depth slope along x) and
    ring{i}_color (RGB); its compositing step is the removable component ring{i}. Axes x, y in
    pixels, y down; laid out for 960x640. Rings 5 to 9 start off-image.
    """,
)
