"""The `olympic_rings` shader: ten depth-composited rings, 80 parameters. The demo program.

A built-in program on top of the pipeline. Each ring is drawn where dist < r, dist > r * ratio
and its depth Z = (x - cx) * tilt exceeds the depth accumulated so far (a z-buffer that keeps
the largest Z), so rings that are tilted the opposite way interlock: each one passes over its
neighbour at one crossing and under it at the other. The Python loop unrolls at trace time,
giving a long chain of `select`s whose conditions depend on every position, radius, ratio and
tilt (Dirac parameters) but not on the colours.

The default draws the five-ring logo at 960x640 (blue, black, red on top; yellow, green below;
top rings tilted +, bottom rings tilted -, so every link alternates over/under). Rings 5 to 9
start just outside the image, invisible, with ranges that let an optimizer pull them in.
"""

from __future__ import annotations

import dirax as dx

N_RINGS = 10
CENTER_RANGE = 200.0  # each centre may move this far (pixels) from its default along x and y

# centre, outer radius, inner/outer ratio, tilt, colour
_LOGO = [
    ((260.0, 275.0), 100.0, 0.8, 0.1, (0.0, 0.506, 0.784)),  # blue
    ((480.0, 275.0), 100.0, 0.8, 0.1, (0.0, 0.0, 0.0)),  # black
    ((700.0, 275.0), 100.0, 0.8, 0.1, (0.933, 0.2, 0.306)),  # red
    ((370.0, 365.0), 100.0, 0.8, -0.1, (0.988, 0.694, 0.192)),  # yellow
    ((590.0, 365.0), 100.0, 0.8, -0.1, (0.0, 0.651, 0.318)),  # green
]
# off-image rings: right of or left of the 960x640 frame, farther than their radius
_HIDDEN = [
    ((-100.0, 120.0), 60.0, 0.8, 0.0, (0.55, 0.3, 0.7)),
    ((-100.0, 520.0), 60.0, 0.8, 0.0, (0.9, 0.5, 0.1)),
    ((1060.0, 120.0), 60.0, 0.8, 0.0, (0.2, 0.7, 0.8)),
    ((1060.0, 520.0), 60.0, 0.8, 0.0, (0.6, 0.6, 0.6)),
    ((480.0, -100.0), 60.0, 0.8, 0.0, (0.8, 0.2, 0.5)),
]


def _declarations() -> dict:
    params = {}
    for i, (center, radius, ratio, tilt, color) in enumerate(_LOGO + _HIDDEN):
        lo = tuple(c - CENTER_RANGE for c in center)
        hi = tuple(c + CENTER_RANGE for c in center)
        params[f"ring{i}_center"] = dx.param(center, lo=lo, hi=hi)
        params[f"ring{i}_radius"] = dx.param(radius, lo=5.0, hi=200.0)
        params[f"ring{i}_ratio"] = dx.param(ratio, lo=0.0, hi=1.0)
        params[f"ring{i}_tilt"] = dx.param(tilt, lo=-1.0, hi=1.0)
        params[f"ring{i}_color"] = dx.param(color, lo=0.0, hi=1.0)
    return params


@dx.program(params=_declarations(), axes=("x", "y"))
def olympic_rings(x, y, p):
    """Ten interlocking rings on white, composited by depth; the default is the Olympic logo.

    Ring i has parameters ring{i}_center (vec2, pixels), ring{i}_radius (outer radius),
    ring{i}_ratio (inner/outer radius in [0, 1]), ring{i}_tilt (depth slope along x) and
    ring{i}_color (RGB). Axes x, y in pixels, y down; laid out for 960x640.
    """
    color = dx.vec3(1.0)
    z_acc = -1e4
    for i in range(N_RINGS):
        center = getattr(p, f"ring{i}_center")
        radius = getattr(p, f"ring{i}_radius")
        dist = dx.length(dx.vec2(x, y) - center)
        z = (x - center.x) * getattr(p, f"ring{i}_tilt")
        inner = radius * getattr(p, f"ring{i}_ratio")
        drawn = (dist < radius) & (dist > inner) & (z > z_acc)
        color = dx.select(drawn, getattr(p, f"ring{i}_color"), color)
        z_acc = dx.select(drawn, z, z_acc)
    return color


olympic_rings.default_size = (960, 640)
