"""The `celtic_knot` shader: ten depth-composited outlined rings in black and white, 42 parameters.

A built-in program on top of the pipeline (dissertation §3.4.1.2). It is the ring shader of
`olympic_rings` with the colour taken away: each ring is a band | |p - c| - r | < w/2 drawn in
white with black borders of width e, where its depth Z = (x - cx) * tilt exceeds the depth
accumulated so far (a z-buffer that keeps the largest Z, starting at -1e4 over white). The
widths are squares of parameters (w = stroke**2, e = edge**2), so they stay positive. There is
no colour cue: the output jumps between black and white only, every parameter is Dirac, and
the gradient comes from the discontinuity pixels alone.

The default is a necklace of eight rings around the image centre at 640x640, each interlaced
with both neighbours (over at one crossing, under at the other). Z depends on x alone, so a
closed chain cannot alternate over/under along every ring (a linear program over the tilts
finds no solution); the default tilts make every link interlace and leave two rings (the
leftmost and the rightmost) with two overs in a row. Rings 8 and 9 start outside the image,
invisible, with ranges that let an optimizer pull them in.
"""

from __future__ import annotations

import math

import dirax as dx

N_RINGS = 10
SIZE = (640, 640)
CENTER_RANGE = 150.0  # each centre may move this far (pixels) from its default along x and y

# the necklace: eight rings of radius 105 on a circle of radius 170 around the image centre
_NECKLACE_RADIUS = 170.0
_RING_RADIUS = 105.0
_TILTS = (1.0, 0.32, -0.33, 0.32, 1.0, 0.32, -0.33, 0.32)  # from the linear program above
_VISIBLE = [
    (
        (
            SIZE[0] / 2 + _NECKLACE_RADIUS * math.cos(2 * math.pi * k / len(_TILTS)),
            SIZE[1] / 2 + _NECKLACE_RADIUS * math.sin(2 * math.pi * k / len(_TILTS)),
        ),
        _RING_RADIUS,
        tilt,
    )
    for k, tilt in enumerate(_TILTS)
]
# off-image rings, left and right of the frame, farther than their radius plus the stroke
_HIDDEN = [((-130.0, 160.0), 60.0, 0.0), ((770.0, 480.0), 60.0, 0.0)]
LAYOUT = _VISIBLE + _HIDDEN  # (centre, radius, tilt) per ring

STROKE = 4.5  # w = 20.25 px
EDGE = 2.0  # e = 4 px


def _declarations() -> dict:
    params = {
        "stroke": dx.param(STROKE, lo=2.0, hi=math.sqrt(60.0)),  # w in [4, 60] px
        "edge": dx.param(EDGE, lo=1.0, hi=math.sqrt(15.0)),  # e in [1, 15] px
    }
    for i, (center, radius, tilt) in enumerate(LAYOUT):
        lo = tuple(round(c - CENTER_RANGE, 6) for c in center)
        hi = tuple(round(c + CENTER_RANGE, 6) for c in center)
        params[f"ring{i}_center"] = dx.param(center, lo=lo, hi=hi)
        params[f"ring{i}_radius"] = dx.param(radius, lo=20.0, hi=250.0)
        params[f"ring{i}_tilt"] = dx.param(tilt, lo=-1.0, hi=1.0)
    init = init_ranges()
    return {name: decl.hinted(init=init[name]) for name, decl in params.items()}


def init_ranges(size=SIZE) -> dict:
    """Where an optimizer draws random starts: centres uniform in the middle 60% of the image,
    radius in [60, 150], tilt in [-1, 1], stroke in [3.5, 5.5] (w from 12 to 30 px) and edge in
    [1.4, 2.5] (e from 2 to 6 px). name -> (lo, hi), per-component tuples for vectors."""
    w, h = size
    ranges: dict[str, tuple[float, float] | tuple[tuple[float, ...], tuple[float, ...]]] = {
        "stroke": (3.5, 5.5),
        "edge": (1.4, 2.5),
    }
    for i in range(N_RINGS):
        ranges[f"ring{i}_center"] = ((0.2 * w, 0.2 * h), (0.8 * w, 0.8 * h))
        ranges[f"ring{i}_radius"] = (60.0, 150.0)
        ranges[f"ring{i}_tilt"] = (-1.0, 1.0)
    return ranges


@dx.program(params=_declarations(), axes=("x", "y"), size=SIZE)
def celtic_knot(x, y, p):
    """Ten outlined rings in black and white, interlaced by depth; the default is a necklace.

    Globals: stroke (band width w = stroke**2, pixels) and edge (border width e = edge**2).
    Ring i: ring{i}_center (vec2, pixels), ring{i}_radius (radius of the band's middle) and
    ring{i}_tilt (depth slope along x: Z = (x - cx) * tilt; the largest Z is in front). A ring
    covers | |p - c| - r | < w/2 and is black within e of the band's borders, white inside;
    the background is white. Grey output as RGB. Axes x, y in pixels, y down; 640x640.
    """
    half = p.stroke * p.stroke * 0.5
    inner_half = half - p.edge * p.edge  # |offset| beyond this is the black border
    grey = 1.0
    z_acc = -1e4
    for i in range(N_RINGS):
        center = getattr(p, f"ring{i}_center")
        offset = dx.abs(dx.length(dx.vec2(x, y) - center) - getattr(p, f"ring{i}_radius"))
        z = (x - center.x) * getattr(p, f"ring{i}_tilt")
        drawn = (offset < half) & (z > z_acc)
        shade = dx.select(offset > inner_half, 0.0, 1.0)
        new_grey = dx.select(drawn, shade, grey)
        new_z = dx.select(drawn, z, z_acc)
        grey, z_acc = dx.eliminate_if_unused(f"ring{i}", (new_grey, new_z), (grey, z_acc))
    return dx.vec3(grey, grey, grey)
