"""The `siggraph_logo` shader: a two-lobed mark sphere-traced from an SDF, 43 parameters.

A built-in program on top of the pipeline (dissertation §3.4.1.3, after the structure of Inigo
Quilez's SIGGRAPH-logo Shadertoy, re-authored here from that description only). Each half of
the mark is a sphere cut by a half-space, minus an elliptical cone whose apex sits at the
camera, so the cone is seen as an ellipse that bites a "C" out of the half-disk; the second half
is the first mirrored through the view axis (x, y) -> (-x, -y). The halves are joined by a min,
which also labels them, and `dx.raymarch` traces the union in 64 steps from a pinhole camera
(focal length half the image width). Each half has its own ambient colour and is lit by its own
directional and point light; the diffuse terms are clamped with `select` (as in the
dissertation's code), which makes the light parameters Dirac but independent of the loop.

Parameters (43): camera origin (3) and angles (3); the half-space's normal angles (2) and
offset, the sphere radius, the cone's axis angles (2), half angle, ellipse rotation and ratio
(7); per half: directional light angles (2), point light position (3), ambient (3) and the two
diffuse colours (3 + 3). The loop depends on the camera and the geometry (`raymarch_params`:
no random variables there).
"""

from __future__ import annotations

import math

import dirax as dx

SIZE = (960, 960)
STEPS = 64
T_MAX = 8.0
FOCAL = SIZE[0] / 2  # pixels

CAMERA = (0.0, 0.0, -1.9)
PLANE_ANGLES = (0.5, 0.0)  # the half-space normal's angle in the image plane, and out of it
PLANE_OFFSET = 0.035  # half the gap between the halves (world units)
RADIUS = 1.0
CONE_AXIS = (0.36, -0.2)  # yaw (about y) and pitch (about x) of the cone's axis from +z
CONE_ANGLE = 0.27  # half angle (radians)
CONE_ROLL = 0.3  # rotation of the ellipse about the axis
CONE_RATIO = 0.85  # minor / major axis of the ellipse
HALVES = {
    "a": {"ambient": (0.07, 0.2, 0.48), "diffuse": (0.04, 0.06, 0.12), "point": (0.02, 0.03, 0.05)},
    "b": {"ambient": (0.17, 0.45, 0.66), "diffuse": (0.04, 0.08, 0.1), "point": (0.02, 0.04, 0.05)},
}
LIGHT_ANGLES = (0.6, 0.7)  # azimuth (about y, from -z), elevation
POINT_LIGHT = (1.5, 2.0, -3.0)

RAYMARCH_PARAMS = (
    "cam_origin",
    "cam_angles",
    "plane_angles",
    "plane_offset",
    "radius",
    "cone_axis",
    "cone_angle",
    "cone_roll",
    "cone_ratio",
)


def _params() -> dict:
    out = {
        "cam_origin": dx.param(CAMERA, lo=(-2.0, -2.0, -6.0), hi=(2.0, 2.0, -1.2)),
        "cam_angles": dx.param((0.0, 0.0, 0.0), lo=-0.6, hi=0.6),
        "plane_angles": dx.param(PLANE_ANGLES, lo=(-math.pi, -1.0), hi=(math.pi, 1.0)),
        "plane_offset": dx.param(PLANE_OFFSET, lo=-0.5, hi=0.5),
        "radius": dx.param(RADIUS, lo=0.3, hi=2.0),
        "cone_axis": dx.param(CONE_AXIS, lo=-0.8, hi=0.8),
        "cone_angle": dx.param(CONE_ANGLE, lo=0.05, hi=0.6),
        "cone_roll": dx.param(CONE_ROLL, lo=-math.pi, hi=math.pi),
        "cone_ratio": dx.param(CONE_RATIO, lo=0.4, hi=1.0),
    }
    for half, colors in HALVES.items():
        out[f"light_{half}"] = dx.param(LIGHT_ANGLES, lo=(-math.pi, -1.5), hi=(math.pi, 1.5))
        out[f"point_{half}"] = dx.param(POINT_LIGHT, lo=-6.0, hi=6.0)
        out[f"ambient_{half}"] = dx.param(colors["ambient"], lo=0.0, hi=1.0)
        out[f"diffuse_{half}"] = dx.param(colors["diffuse"], lo=0.0, hi=1.0)
        out[f"point_color_{half}"] = dx.param(colors["point"], lo=0.0, hi=1.0)
    init = init_ranges()
    return {
        name: decl.hinted(init=init[name], scale=PARAM_SCALES.get(name, DEFAULT_SCALE))
        for name, decl in out.items()
    }


def turn(v, yaw, pitch, roll=0.0):
    """v turned by roll about z, then pitch about x, then yaw about y (dx values or floats)."""
    cos, sin = (dx.cos, dx.sin) if isinstance(yaw, dx.Expr) else (math.cos, math.sin)
    x, y, z = v
    if not (isinstance(roll, float | int) and roll == 0):
        x, y = x * cos(roll) - y * sin(roll), x * sin(roll) + y * cos(roll)
    y, z = y * cos(pitch) - z * sin(pitch), y * sin(pitch) + z * cos(pitch)
    x, z = x * cos(yaw) + z * sin(yaw), -x * sin(yaw) + z * cos(yaw)
    return dx.vec3(x, y, z)


def half_sdf(q, p):
    """One half in its own frame: (sphere ∩ half-space) minus the elliptical cone."""
    theta, phi = p.plane_angles.x, p.plane_angles.y
    normal = dx.vec3(dx.cos(theta) * dx.cos(phi), dx.sin(theta) * dx.cos(phi), dx.sin(phi))
    solid = dx.max(dx.length(q) - p.radius, p.plane_offset - dx.dot(q, normal))
    axis = turn((0.0, 0.0, 1.0), p.cone_axis.x, p.cone_axis.y)
    u = turn((1.0, 0.0, 0.0), p.cone_axis.x, p.cone_axis.y, p.cone_roll)
    v = turn((0.0, 1.0, 0.0), p.cone_axis.x, p.cone_axis.y, p.cone_roll)
    rel = q - p.cam_origin  # the apex: at the camera
    across = dx.sqrt(dx.dot(rel, u) ** 2 + (dx.dot(rel, v) / p.cone_ratio) ** 2 + 1e-12)
    # a cone of half angle a: across cos a - along sin a (< 0 inside); scaled by the ratio so
    # the function grows no faster than the distance (sphere tracing stays conservative)
    cone = (across * dx.cos(p.cone_angle) - dx.dot(rel, axis) * dx.sin(p.cone_angle)) * p.cone_ratio
    return dx.max(solid, -cone)


def logo_sdf(p):
    def sdf(q):
        a = half_sdf(q, p)
        b = half_sdf(dx.vec3(-q.x, -q.y, q.z), p)  # the mirrored half
        return dx.min(a, b), dx.select(a <= b, 0.0, 1.0)

    return sdf


def _shade(p, half: str, pos, normal):
    light = getattr(p, f"light_{half}")
    az, el = light.x, light.y
    direction = dx.vec3(dx.cos(el) * dx.sin(az), dx.sin(el), -dx.cos(el) * dx.cos(az))
    lambert = dx.dot(normal, direction)
    to_point = dx.normalize(getattr(p, f"point_{half}") - pos)
    spot = dx.dot(normal, to_point)
    return (
        getattr(p, f"ambient_{half}")
        + getattr(p, f"diffuse_{half}") * dx.select(lambert > 0.0, lambert, 0.0)
        + getattr(p, f"point_color_{half}") * dx.select(spot > 0.0, spot, 0.0)
    )


def build(steps: int = STEPS, gradient: str = "implicit") -> dx.Program:
    """The shader with `steps` sphere-tracing steps; gradient "implicit" or "unrolled"."""

    @dx.program(
        params=PARAMS,
        axes=("x", "y"),
        name="siggraph_logo",
        size=SIZE,
        raymarch_params=RAYMARCH_PARAMS,
    )
    def siggraph_logo(x, y, p):
        """A two-lobed mark: two half-spheres with elliptical bites, sphere-traced from a
        pinhole camera (cam_origin, cam_angles: yaw, pitch, roll; focal length half the image
        width), each half lit by ambient_*, a directional light (light_*: azimuth, elevation;
        colour diffuse_*) and a point light (point_*, colour point_color_*). Geometry:
        plane_angles, plane_offset (the gap), radius, cone_axis, cone_angle, cone_roll,
        cone_ratio. White background. Axes x, y in pixels, y down; 960x960."""
        a = p.cam_angles
        ray = dx.vec3(x - SIZE[0] / 2, SIZE[1] / 2 - y, FOCAL)
        direction = dx.normalize(turn(ray, a.x, a.y, a.z))
        hit = dx.raymarch(
            logo_sdf(p), p.cam_origin, direction, steps=steps, t_max=T_MAX, gradient=gradient
        )
        color = dx.select(
            hit.label < 0.5,
            _shade(p, "a", hit.position, hit.normal),
            _shade(p, "b", hit.position, hit.normal),
        )
        return dx.select(hit.hit, color, dx.vec3(1.0))

    return siggraph_logo


def init_ranges() -> dict:
    """Random starts: geometry near the reference layout, random colours and lights."""
    ranges = {
        "cam_origin": ((-0.1, -0.1, -2.0), (0.1, 0.1, -1.8)),
        "cam_angles": ((-0.05,) * 3, (0.05,) * 3),
        "plane_angles": ((0.3, -0.1), (0.7, 0.1)),
        "plane_offset": (0.0, 0.08),
        "radius": (0.9, 1.1),
        "cone_axis": ((0.25, -0.3), (0.45, -0.1)),
        "cone_angle": (0.2, 0.33),
        "cone_roll": (0.0, 0.6),
        "cone_ratio": (0.7, 1.0),
    }
    for half in HALVES:
        ranges[f"light_{half}"] = ((-1.2, -0.3), (1.2, 1.3))
        ranges[f"point_{half}"] = ((-3.0, -3.0, -4.0), (3.0, 3.0, -1.0))
        for name in ("ambient", "diffuse", "point_color"):
            ranges[f"{name}_{half}"] = ((0.0,) * 3, (1.0,) * 3)
    return ranges


# natural scales for Adam and FD steps: angles in radians, lengths in world units
DEFAULT_SCALE = 0.5
PARAM_SCALES = {
    "plane_offset": 0.1,
    "cone_angle": 0.1,
    "cone_ratio": 0.2,
    **{f"{n}_{h}": 1.0 for n in ("ambient", "diffuse", "point_color") for h in HALVES},
    **{f"point_{h}": 2.0 for h in HALVES},
}
PARAMS = _params()  # with their init ranges and scales

siggraph_logo = build()
