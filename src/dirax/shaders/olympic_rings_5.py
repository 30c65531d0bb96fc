"""The `olympic_rings_5` shader: the olympic_rings shader with only five rings (40 parameters).

A built-in program on top of the pipeline, built by `olympic_rings.make_rings_program`: the
same depth-composited rings, with defaults that draw the five-ring logo at 960x640 and no
spare rings. The dissertation's 5-ring variant (§3.4.1.1) is faster per iteration than the
10-ring one but converges less often from random starts.
"""

from __future__ import annotations

from dirax.shaders.olympic_rings import LOGO, make_rings_program

olympic_rings_5 = make_rings_program(
    LOGO,
    "olympic_rings_5",
    """Five interlocking rings on white, composited by depth; the default is the Olympic logo.

    Ring i (0 to 4) has parameters ring{i}_center (vec2, pixels), ring{i}_radius (outer
    radius), ring{i}_ratio (inner/outer radius in [0, 1]), ring{i}_tilt (depth slope along x)
    and ring{i}_color (RGB); its compositing step is the removable component ring{i}. Axes x, y
    in pixels, y down; laid out for 960x640.
    """,
)
