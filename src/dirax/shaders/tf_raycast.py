"""The `tf_raycast` shader: a "TF" logo of four boxes, ray-cast analytically, 31 parameters.

A built-in program on top of the pipeline (dissertation §3.4.1.5). An orthographic camera casts
one ray per pixel; each of four axis-aligned boxes is intersected in closed form (the slab
method: per axis t = (bmin - o) / d and (bmax - o) / d, entry = the largest of the per-axis
minima, exit = the smallest of the maxima; a hit when exit > 0 and entry <= exit), and a chain
of `select`s keeps the nearest hit, its normal chosen by the slab the ray entered last. There is
no loop, so the general Aδ rules (and random variables) apply to every Dirac parameter: the
camera, the light angles (the diffuse term is clamped with a `select`) and the boxes.

The boxes form the TensorFlow-style logo: a T (top bar, box 0, and stem, box 1) seen from the
front, whose stem is also the spine of an F seen from the +x side (top bar, box 2, and middle
bar, box 3, both running back along +z). Only box 0 is placed freely; the others are tied to it
so that faces stay connected. The default 3/4 view from the front, the right and above shows
the T on the left and the F on the right, orange on white, at 640x640.
"""

from __future__ import annotations

import math

import dirax as dx

SIZE = (640, 640)
FAR = 1e9  # "no hit yet" ray distance
EPS = 1e-6  # ray-direction components smaller than this are replaced by it

# reference layout (world units, y up, z away from the front of the T)
BOX0_CENTER = (0.0, 1.6, 0.0)  # the T's top bar
BOX0_HALF = (1.5, 0.35, 0.35)
BOX1_HALF = (0.35, 1.5)  # the stem: half width (x) and half height (y); depth as box 0
BOX1_DZ = 0.0  # stem z offset from box 0
BOX2_HALF = (0.35, 0.35, 1.0)  # the F's top bar, behind the T's bar, right faces flush
BOX3_HALF = (0.3, 0.7)  # the F's middle bar: half height (y) and half length (z)
BOX3_DY = 0.0  # middle bar height above the stem's centre
CAM_ANGLES = (-0.75, 0.45, 0.0)  # yaw (about y), pitch (about x, + looks down), roll (about z)
LOOK_AT = (0.07, 0.368, 0.308)  # projects to the image centre: the logo is centred
CAM_DISTANCE = 10.0
SCALE = 0.0086  # world units per pixel on the image plane
LIGHT_ANGLES = (0.35, 0.9)  # azimuth (about y, from the -z axis), elevation
AMBIENT = (0.45, 0.18, 0.0)
DIFFUSE = (0.65, 0.5, 0.15)


def rotate(v, angles):
    """v turned by roll about z, then pitch about x, then yaw about y (angles = yaw, pitch,
    roll). Works on dx vectors and on plain tuples (for the defaults)."""
    yaw, pitch, roll = angles
    cos, sin = (dx.cos, dx.sin) if isinstance(yaw, dx.Expr) else (math.cos, math.sin)
    x, y, z = v
    x, y = x * cos(roll) - y * sin(roll), x * sin(roll) + y * cos(roll)
    y, z = y * cos(pitch) - z * sin(pitch), y * sin(pitch) + z * cos(pitch)
    x, z = x * cos(yaw) + z * sin(yaw), -x * sin(yaw) + z * cos(yaw)
    return x, y, z


def _camera_origin() -> tuple[float, float, float]:
    forward = rotate((0.0, 0.0, 1.0), CAM_ANGLES)
    return tuple(round(c - CAM_DISTANCE * f, 4) for c, f in zip(LOOK_AT, forward, strict=True))


CAM_ORIGIN = _camera_origin()


def _around(value, spread, lo=None, hi=None):
    """A dx.param at `value` whose range is value +- spread (componentwise), clipped."""
    if isinstance(value, tuple):
        low = tuple(v - spread if lo is None else max(lo, v - spread) for v in value)
        high = tuple(v + spread if hi is None else min(hi, v + spread) for v in value)
        return dx.param(value, lo=low, hi=high)
    low = value - spread if lo is None else max(lo, value - spread)
    high = value + spread if hi is None else min(hi, value + spread)
    return dx.param(value, lo=low, hi=high)


_BOUNDS = {  # defaults and ranges; PARAMS adds the fit hints
    "scale": dx.param((SCALE, SCALE), lo=0.3 * SCALE, hi=3.0 * SCALE),
    "cam_origin": dx.param(CAM_ORIGIN, lo=-15.0, hi=15.0),  # views from any side at ~10
    "cam_angles": dx.param(CAM_ANGLES, lo=(-math.pi, -1.5, -math.pi), hi=(math.pi, 1.5, math.pi)),
    "ambient": dx.param(AMBIENT, lo=0.0, hi=1.0),
    "diffuse": dx.param(DIFFUSE, lo=0.0, hi=1.0),
    "light_angles": dx.param(LIGHT_ANGLES, lo=(-math.pi, -1.5), hi=(math.pi, 1.5)),
    "box0_center": _around(BOX0_CENTER, 2.0),
    "box0_half": _around(BOX0_HALF, 2.0, lo=0.05),
    "box1_half": _around(BOX1_HALF, 2.0, lo=0.05),
    "box1_dz": _around(BOX1_DZ, 2.0),
    "box2_half": _around(BOX2_HALF, 2.0, lo=0.05),
    "box3_half": _around(BOX3_HALF, 2.0, lo=0.05),
    "box3_dy": _around(BOX3_DY, 2.0),
}


_DEFAULTS = {
    "box0_center": BOX0_CENTER,
    "box0_half": BOX0_HALF,
    "box1_half": BOX1_HALF,
    "box1_dz": BOX1_DZ,
    "box2_half": BOX2_HALF,
    "box3_half": BOX3_HALF,
    "box3_dy": BOX3_DY,
}


def boxes(p):
    """The four boxes as (centre, half-size) pairs of dx vectors, ties applied."""
    c0, h0 = p.box0_center, p.box0_half
    h1x, h1y = p.box1_half.x, p.box1_half.y
    stem_c = dx.vec3(c0.x, c0.y - h0.y - h1y, c0.z + p.box1_dz)
    stem_h = dx.vec3(h1x, h1y, h0.z)
    h2 = p.box2_half
    flush_x = c0.x + h1x  # the stem's right face; the F's bars share it
    top_c = dx.vec3(flush_x - h2.x, c0.y + h0.y - h2.y, c0.z + h0.z + h2.z)
    h3y, h3z = p.box3_half.x, p.box3_half.y
    mid_c = dx.vec3(flush_x - h2.x, stem_c.y + p.box3_dy, stem_c.z + h0.z + h3z)
    mid_h = dx.vec3(h2.x, h3y, h3z)
    return [(c0, h0), (stem_c, stem_h), (top_c, h2), (mid_c, mid_h)]


def init_ranges() -> dict:
    """Where an optimizer draws random starts: the geometry within 0.25 (world units) of the
    reference layout, the camera near it (scale +-10%, origin +-0.3, angles +-0.15 rad), random
    colours in [0, 1]^3 and random light angles (azimuth in [-1.2, 1.2], elevation in
    [-0.3, 1.3], lights in front of the logo). name -> (lo, hi), per component for vectors."""

    def near(value, spread):
        values = value if isinstance(value, tuple) else (value,)
        lo = tuple(round(v - spread, 6) for v in values)
        hi = tuple(round(v + spread, 6) for v in values)
        return (lo, hi) if isinstance(value, tuple) else (lo[0], hi[0])

    ranges = {
        "scale": near((SCALE, SCALE), 0.1 * SCALE),
        "cam_origin": near(CAM_ORIGIN, 0.3),
        "cam_angles": near(CAM_ANGLES, 0.15),
        "ambient": ((0.0,) * 3, (1.0,) * 3),
        "diffuse": ((0.0,) * 3, (1.0,) * 3),
        "light_angles": ((-1.2, -0.3), (1.2, 1.3)),
    }
    for name, value in _DEFAULTS.items():
        ranges[name] = near(value, 0.25)
    return ranges


# natural scales (the dissertation's args_range of 0.5 for this shader): Adam steps and the
# random-variable jitter are measured in these units, not in the wide declared ranges
PARAM_SCALES = {
    name: (1.0 if name in ("ambient", "diffuse") else 0.5 * SCALE if name == "scale" else 0.5)
    for name in _BOUNDS
}
INIT_RANGES = init_ranges()
# every parameter declares where random starts are drawn and its natural scale
PARAMS = {
    name: decl.hinted(init=INIT_RANGES[name], scale=PARAM_SCALES[name])
    for name, decl in _BOUNDS.items()
}


@dx.program(params=PARAMS, axes=("x", "y"), size=SIZE)
def tf_raycast(x, y, p):
    """A TF logo of four boxes under an orthographic camera, lit by one directional light.

    Camera: scale (vec2, world units per pixel along x and y), cam_origin (vec3, the ray origin
    at the image centre) and cam_angles (vec3: yaw about y, pitch about x, roll about z; the
    rays run along the turned +z). Light: light_angles (vec2: azimuth, elevation; the light
    comes from the -z side at 0, 0), ambient and diffuse (RGB); a face's colour is ambient +
    diffuse * max(<normal, light>, 0). Boxes: box0_center and box0_half (the T's top bar, free),
    box1_half (stem half width and half height) and box1_dz (its z offset), box2_half (the F's
    top bar, vec3), box3_half (the F's middle bar, half height and half length) and box3_dy
    (its height above the stem's centre). White where no box is hit. Axes x, y in pixels, y
    down; 640x640.
    """
    angles = (p.cam_angles.x, p.cam_angles.y, p.cam_angles.z)
    right = dx.vec3(*rotate((1.0, 0.0, 0.0), angles))
    up = dx.vec3(*rotate((0.0, 1.0, 0.0), angles))
    # no division by zero for rays along an axis: tiny components are replaced by EPS
    d = dx.vec3(*(dx.select(dx.abs(c) < EPS, EPS, c) for c in rotate((0.0, 0.0, 1.0), angles)))
    inv = 1.0 / d
    facing = dx.vec3(*(dx.select(c > 0.0, -1.0, 1.0) for c in d))  # an entered slab's normal
    origin = p.cam_origin + right * ((x - SIZE[0] / 2) * p.scale.x)
    origin = origin + up * ((SIZE[1] / 2 - y) * p.scale.y)

    t_best = FAR
    normal = dx.vec3(0.0)
    for center, half in boxes(p):
        t0 = (center - half - origin) * inv
        t1 = (center + half - origin) * inv
        near, far = dx.min(t0, t1), dx.max(t0, t1)
        t_enter = dx.max(dx.max(near.x, near.y), near.z)
        t_exit = dx.min(dx.min(far.x, far.y), far.z)
        hit = (t_exit > 0.0) & (t_enter <= t_exit) & (t_enter < t_best)
        on_x = (near.x >= near.y) & (near.x >= near.z)
        on_y = (near.y >= near.z) & ~on_x
        n = dx.select(
            on_x,
            dx.vec3(facing.x, 0.0, 0.0),
            dx.select(on_y, dx.vec3(0.0, facing.y, 0.0), dx.vec3(0.0, 0.0, facing.z)),
        )
        normal = dx.select(hit, n, normal)
        t_best = dx.select(hit, t_enter, t_best)

    az, el = p.light_angles.x, p.light_angles.y
    light = dx.vec3(dx.cos(el) * dx.sin(az), dx.sin(el), -dx.cos(el) * dx.cos(az))
    lambert = dx.dot(normal, light)
    shade = p.ambient + p.diffuse * dx.select(lambert > 0.0, lambert, 0.0)
    return dx.select(t_best < FAR, shade, dx.vec3(1.0))
