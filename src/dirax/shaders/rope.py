"""The `rope` shaders: ropes drawn as thick stroked quadratic Bézier chains that pass over
and under themselves by a depth spline (dissertation §3.4.2, the knot-tying animations).

A built-in program family on top of the pipeline, built by `make_rope(n_segments)`; the
animation-sequence fit (`dirax.optimize.sequence`) grows it one segment per keyframe.

Parameterisation (a control-point chain; every name is per rope r):

- `rope{r}_p{k}` (vec2, k = 0..N): the joints. Segment k is the quadratic Bézier from joint k
  through control `rope{r}_c{k}` (vec2, k = 0..N-1) to joint k + 1, so the chain is continuous
  by construction and linear in its points (interpolating two keyframes point by point is an
  interpolation of curves).
- `rope{r}_z{k}` (joints) and `rope{r}_zc{k}` (controls): the depth, a quadratic Bézier in the
  same curve parameter t, continuous at the joints. The largest depth is in front.
- `rope{r}_color` (RGB): the fill colour. Globals: `width` (stroke width w = width**2 px),
  `edge` (dark edge band e = edge**2 px at both borders) and `edge_color` (RGB).

Distance to a segment B(t) = A + t (2a + t b), a = C - A, b = A - 2C + B: `NEWTON_STEPS`
Gauss-Newton steps t <- clamp(t - q.B'/B'.B', 0, 1), q = B(t) - pixel, from each of the fixed
`STARTS`, and the least squared distance |q|^2 kept with `min` (continuous: Aδ needs the stroke
borders to be flips of continuous functions; a `select` on sampled t would hide them from its
axis choice). Everything is traced DSL arithmetic; no square roots (squared distances are
compared with (w/2)^2). Compositing is a z-buffer over segments in order: a segment covers
the pixels within w/2 of it and is drawn over what is there when its depth at its own closest
point is larger, except against the previous segment of the same rope, where the nearer one
wins (the union of the two strokes, so joints show no edge band across the rope). Hence a
rope can only cross itself with at least one segment between the two crossing pieces. The
pixel is `edge_color` when the drawn segment is farther than w/2 - e, the rope's colour inside,
white off the ropes. Each rope is a removable component `rope{r}`.
"""

from __future__ import annotations

import dirax as dx

SIZE = (480, 480)  # layout of the defaults (pixels); `resampled` draws it at any size
MARGIN = 240.0  # joints and controls may leave the frame by this much
POINT_SCALE = 100.0  # a point's natural scale (px) for the optimizer's normalisation
STARTS = (1 / 6, 1 / 2, 5 / 6)  # Gauss-Newton starts on t per segment
NEWTON_STEPS = 2
EDGE_COLOR = (0.1, 0.08, 0.06)

# the default 4-segment rope: in from the left, a loop over itself, out to the bottom right
_POINTS = [(50.0, 330.0), (280.0, 300.0), (330.0, 150.0), (180.0, 160.0), (330.0, 440.0)]
_CONTROLS = [(170.0, 340.0), (380.0, 250.0), (270.0, 60.0), (110.0, 240.0)]
_DEPTHS = [0.0, -0.2, 0.0, 0.3, 0.6]
_CONTROL_DEPTHS = [-0.1, -0.1, 0.2, 0.5]


def names(rope: int, n_segments: int) -> dict[str, list[str]]:
    """The parameter names of rope `rope` with `n_segments` segments, by kind."""
    r = f"rope{rope}_"
    return {
        "points": [f"{r}p{k}" for k in range(n_segments + 1)],
        "controls": [f"{r}c{k}" for k in range(n_segments)],
        "depths": [f"{r}z{k}" for k in range(n_segments + 1)],
        "control_depths": [f"{r}zc{k}" for k in range(n_segments)],
        "color": [f"{r}color"],
    }


def depth_names(segments) -> list[str]:
    """Every depth parameter (joint and control depths) of a rope program's layout."""
    out = []
    for r, n in enumerate(_counts(segments)):
        kinds = names(r, n)
        out += kinds["depths"] + kinds["control_depths"]
    return out


def _counts(n_segments) -> tuple[int, ...]:
    counts = (n_segments,) if isinstance(n_segments, int) else tuple(n_segments)
    if not counts or any(not isinstance(n, int) or n < 1 for n in counts):
        raise dx.ParamError(f"a rope needs 1 or more segments per rope, got {n_segments!r}")
    return counts


def default_rope(n_segments: int, rope: int = 0) -> dict:
    """Parameters of one rope with `n_segments` segments: the default loop for 4, else a
    straight rope across the middle (rope r lower by 60 px per r)."""
    kinds = names(rope, n_segments)
    if n_segments == len(_CONTROLS) and rope == 0:
        points, controls = _POINTS, _CONTROLS
        depths, control_depths = _DEPTHS, _CONTROL_DEPTHS
    else:
        y = 240.0 + 60.0 * rope
        xs = [60.0 + 360.0 * k / (2 * n_segments) for k in range(2 * n_segments + 1)]
        points = [(xs[2 * k], y) for k in range(n_segments + 1)]
        controls = [(xs[2 * k + 1], y) for k in range(n_segments)]
        depths, control_depths = [0.0] * (n_segments + 1), [0.0] * n_segments
    colors = [(0.86, 0.55, 0.22), (0.25, 0.45, 0.8), (0.35, 0.65, 0.3), (0.75, 0.3, 0.45)]
    out: dict[str, float | tuple[float, ...]] = dict(zip(kinds["points"], points, strict=True))
    out.update(zip(kinds["controls"], controls, strict=True))
    out.update(zip(kinds["depths"], depths, strict=True))
    out.update(zip(kinds["control_depths"], control_depths, strict=True))
    out[kinds["color"][0]] = colors[rope % len(colors)]
    return out


def _declarations(counts, defaults) -> dict:
    w, h = SIZE
    lo, hi = (-MARGIN, -MARGIN), (w + MARGIN, h + MARGIN)
    params = {
        "width": dx.param(defaults.get("width", 6.0), lo=2.0, hi=12.0),  # w in [4, 144] px
        "edge": dx.param(defaults.get("edge", 2.2), lo=0.5, hi=5.0),  # e in [0.25, 25] px
        "edge_color": dx.param(defaults.get("edge_color", EDGE_COLOR), lo=0.0, hi=1.0),
    }
    for r, n in enumerate(counts):
        kinds = names(r, n)
        base = default_rope(n, r)
        value = {**base, **{k: v for k, v in defaults.items() if k in base}}
        for name in kinds["points"] + kinds["controls"]:
            params[name] = dx.param(tuple(value[name]), lo=lo, hi=hi)
        for name in kinds["depths"] + kinds["control_depths"]:
            params[name] = dx.param(float(value[name]), lo=-2.0, hi=2.0)
        params[kinds["color"][0]] = dx.param(tuple(value[kinds["color"][0]]), lo=0.0, hi=1.0)
    unknown = sorted(set(defaults) - set(params))
    if unknown:
        raise dx.ParamError(f"defaults name no rope parameter: {', '.join(unknown)}")
    init, scales = init_ranges(counts), _scales(counts)
    return {
        name: decl.hinted(init=init[name], scale=scales.get(name)) for name, decl in params.items()
    }


def _scales(counts) -> dict[str, float]:
    """Natural scales: POINT_SCALE px for joints and controls, 1 for depths."""
    scales = {}
    for r, n in enumerate(counts):
        kinds = names(r, n)
        scales.update({k: POINT_SCALE for k in kinds["points"] + kinds["controls"]})
        scales.update({k: 1.0 for k in kinds["depths"] + kinds["control_depths"]})
    return scales


def init_ranges(segments, size=SIZE) -> dict:
    """Where a fit from scratch draws random starts: joints and controls uniform in the middle
    60% of the image, depths in [-1, 1], width in [4, 7] (w from 16 to 49 px), edge in [1.5,
    2.5], colours in [0, 1]^3. name -> (lo, hi), per-component tuples for vectors."""
    w, h = size
    ranges = {"width": (4.0, 7.0), "edge": (1.5, 2.5), "edge_color": ((0.0,) * 3, (0.3,) * 3)}
    for r, n in enumerate(_counts(segments)):
        kinds = names(r, n)
        for name in kinds["points"] + kinds["controls"]:
            ranges[name] = ((0.2 * w, 0.2 * h), (0.8 * w, 0.8 * h))
        for name in kinds["depths"] + kinds["control_depths"]:
            ranges[name] = (-1.0, 1.0)
        ranges[kinds["color"][0]] = ((0.0,) * 3, (1.0,) * 3)
    return ranges


def nearest_on_segment(x, y, a_pt, c_pt, b_pt):
    """(t, squared distance) of the point of the quadratic Bézier (a_pt, c_pt, b_pt) nearest
    to (x, y). Gauss-Newton on t from each of STARTS, the nearest result kept: the distance is
    a min of continuous functions, hence continuous (t, which only the depth reads, jumps)."""
    ax, ay = c_pt.x - a_pt.x, c_pt.y - a_pt.y
    bx, by = a_pt.x - 2.0 * c_pt.x + b_pt.x, a_pt.y - 2.0 * c_pt.y + b_pt.y
    dx0, dy0 = a_pt.x - x, a_pt.y - y  # q(t) = B(t) - pixel = d0 + t (2a + t b)
    best_t = best_d2 = None
    for t in STARTS:
        for _ in range(NEWTON_STEPS):
            # f(t) = q . B'(t), B' = 2a + 2 t b; Gauss-Newton: f' ~ B' . B'
            gx, gy = 2.0 * (ax + t * bx), 2.0 * (ay + t * by)
            qx = dx0 + t * (2.0 * ax + t * bx)
            qy = dy0 + t * (2.0 * ay + t * by)
            t = dx.clamp(t - (qx * gx + qy * gy) / (gx * gx + gy * gy + 1e-6), 0.0, 1.0)
        qx = dx0 + t * (2.0 * ax + t * bx)
        qy = dy0 + t * (2.0 * ay + t * by)
        d2 = qx * qx + qy * qy
        if best_d2 is None:
            best_t, best_d2 = t, d2
        else:
            best_t = dx.select(d2 < best_d2, t, best_t)
            best_d2 = dx.min(d2, best_d2)
    return best_t, best_d2


def composite_ropes(x, y, p, counts):
    """The ropes over white, composited by depth (see the module docstring)."""
    hw = p.width * p.width * 0.5
    inner = dx.max(hw - p.edge * p.edge, 0.0)
    hw2, inner2 = hw * hw, inner * inner
    # conditions compare continuous values (d2 with the widths) or the z-buffer, so that Aδ
    # sees every stroke border as a flip of a continuous function
    d2_acc, z_acc, idx_acc, color_acc = 1e10, -1e4, -10.0, dx.vec3(1.0)
    index = 0
    for r, n in enumerate(counts):
        kinds = names(r, n)
        fill = getattr(p, kinds["color"][0])
        before = (d2_acc, z_acc, idx_acc, color_acc)
        for k in range(n):
            a_pt, b_pt = getattr(p, kinds["points"][k]), getattr(p, kinds["points"][k + 1])
            t, d2 = nearest_on_segment(x, y, a_pt, getattr(p, kinds["controls"][k]), b_pt)
            z0, zc = getattr(p, kinds["depths"][k]), getattr(p, kinds["control_depths"][k])
            z1 = getattr(p, kinds["depths"][k + 1])
            s = 1.0 - t
            z = s * s * z0 + 2.0 * s * t * zc + t * t * z1
            if k == 0:
                beats = z > z_acc
            else:  # against the previous segment of this rope: the nearer one (a union)
                adjacent = idx_acc > index - 1.5
                beats = (adjacent & (d2 < d2_acc)) | (~adjacent & (z > z_acc))
            drawn = (d2 < hw2) & beats
            shade = dx.select(d2 > inner2, p.edge_color, fill)
            d2_acc = dx.select(drawn, d2, d2_acc)
            z_acc = dx.select(drawn, z, z_acc)
            idx_acc = dx.select(drawn, float(index), idx_acc)
            color_acc = dx.select(drawn, shade, color_acc)
            index += 1
        after = (d2_acc, z_acc, idx_acc, color_acc)
        d2_acc, z_acc, idx_acc, color_acc = dx.eliminate_if_unused(f"rope{r}", after, before)
    return color_acc


def make_rope(n_segments=4, name: str | None = None, defaults: dict | None = None) -> dx.Program:
    """A rope shader with `n_segments` segments (an int: one rope; a sequence: one rope per
    entry), laid out for 480x480, declaring init ranges and natural scales. `defaults`
    overrides default parameter values by name. The name defaults to `rope` for the 4-segment
    rope and `rope_<n>` (`rope_<n>_<m>...` for several ropes) otherwise."""
    counts = _counts(n_segments)
    if name is None:
        name = "rope" if counts == (4,) else "rope_" + "_".join(map(str, counts))

    def rope(x, y, p):
        return composite_ropes(x, y, p, counts)

    rope.__doc__ = f"""{len(counts)} rope(s) of {", ".join(map(str, counts))} quadratic Bézier
    segments on white, stroked (width w = width**2, dark edge band e = edge**2, edge_color),
    filled with rope{{r}}_color and composited by the depth spline rope{{r}}_z*/zc* (the larger
    depth is in front). Joints rope{{r}}_p{{k}}, controls rope{{r}}_c{{k}} (vec2, pixels, y
    down), laid out for 480x480. Each rope is the removable component rope{{r}}."""
    declarations = _declarations(counts, defaults or {})
    program = dx.program(params=declarations, axes=("x", "y"), name=name, size=SIZE)(rope)
    program.rope_segments = counts
    return program


rope = make_rope(4)
