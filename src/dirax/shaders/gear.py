"""The `gear` shader: a ray-marched gear wheel (ch. 6 "Gear", spec §10), with RGBx features.

A built-in program on top of the pipeline, the chapter's 3D procedural-geometry shader kind,
written from the math here. The gear lies in the xy plane of its own frame (axis z), spun by
`spin` about that axis; its signed distance is a CSG of

    rim     r − (R + h·clamp(2 cos(TEETH·θ), −1, 1))  cut below r_in    (r, θ polar in xy)
    spokes  r·|sin(θ_s)| − w  for r < r_in, θ_s = θ folded onto one of SPOKES sectors
    hub     r − r_hub, with the axle hole r_hole cut out
    slab    |z| − thickness (the hub's thicker)

scaled by 0.7 (the teeth's radius modulation makes the field steeper than a distance). A
perspective camera orbits it (yaw, pitch, distance: the parameters the learning application
samples) and `dx.raymarch` traces it; Lambert and Blinn–Phong shading under one light, gold
on the rim and teeth, steel on the spokes and hub, a sky gradient where the ray misses.

The shader has the auxiliary features that denoisers take (spec §3.2): `gear_normal_depth`
(the surface normal and the hit distance over T_MAX) and `gear_albedo` (the surface colour
before lighting), declared for RGBx with `dirax.learn.layout.declare_auxiliary`.
"""

from __future__ import annotations

import math

import dirax as dx
from dirax.learn.layout import declare_auxiliary

WIDTH, HEIGHT = 96, 96
STEPS = 48
T_MAX = 8.0
TEETH, SPOKES = 14, 5
R_OUT, TOOTH, R_IN, R_HUB, R_HOLE = 0.9, 0.07, 0.68, 0.24, 0.09
THICK, HUB_THICK, SPOKE_HALF = 0.1, 0.16, 0.05
LIPSCHITZ = 0.7  # the teeth make |∇f| up to ~1.4: step 0.7 of the field so as not to overshoot
FOCAL = 1.6  # image-plane distance, in half-widths of the image
GOLD, STEEL = (0.85, 0.62, 0.25), (0.55, 0.58, 0.62)
LIGHT = (0.48, 0.72, -0.5)  # towards the light, normalised when used

PARAMS = {
    "yaw": dx.param(0.4, lo=-1.2, hi=1.2),
    "pitch": dx.param(0.35, lo=-0.9, hi=0.9),
    "distance": dx.param(2.2, lo=1.6, hi=3.0),
    "spin": dx.param(0.0, lo=0.0, hi=2 * math.pi / TEETH),
}


def polar(q):
    """(r, θ) of q's xy part."""
    return dx.sqrt(q.x * q.x + q.y * q.y), dx.atan2(q.y, q.x)


def gear_sdf(spin):
    """The gear's field at q (its own frame) turned by `spin` about z."""

    def sdf(q):
        r, theta = polar(q)
        theta = theta + spin
        teeth = dx.clamp(2.0 * dx.cos(TEETH * theta), -1.0, 1.0)
        rim = dx.max(r - (R_OUT + TOOTH * teeth), R_IN - r)
        sector = 2.0 * math.pi / SPOKES
        folded = dx.mod(theta + 0.5 * sector, sector) - 0.5 * sector
        spokes = dx.max(r * dx.abs(dx.sin(folded)) - SPOKE_HALF, r - R_IN - 0.02)
        wheel = dx.max(dx.min(rim, spokes), dx.abs(q.z) - THICK)
        hub = dx.max(dx.max(r - R_HUB, R_HOLE - r), dx.abs(q.z) - HUB_THICK)
        return LIPSCHITZ * dx.min(wheel, hub)

    return sdf


def camera_ray(x, y, p):
    """Origin and unit direction of pixel (x, y)'s ray: the camera orbits the gear's centre."""
    cy, sy, cp, sp = dx.cos(p.yaw), dx.sin(p.yaw), dx.cos(p.pitch), dx.sin(p.pitch)
    back = dx.vec3(sy * cp, sp, -cy * cp)  # from the centre towards the camera
    origin = back * p.distance
    forward = -back
    right = dx.vec3(cy, 0.0, sy)
    up = dx.cross(right, forward)
    half = 0.5 * WIDTH
    u, v = (x - half) / half, (0.5 * HEIGHT - y) / half
    return origin, dx.normalize(forward * FOCAL + right * u + up * v)


def shading(x, y, p):
    """(colour, normal, depth, albedo) of pixel (x, y): everything the three programs return."""
    origin, direction = camera_ray(x, y, p)
    hit = dx.raymarch(gear_sdf(p.spin), origin, direction, steps=STEPS, t_max=T_MAX)
    r, _ = polar(hit.position)
    on_rim = r > R_IN - 0.01
    albedo = dx.vec3(*(dx.select(on_rim, g, s) for g, s in zip(GOLD, STEEL, strict=True)))
    light = dx.normalize(dx.vec3(*LIGHT))
    lambert = dx.max(dx.dot(hit.normal, light), 0.0)
    halfway = dx.normalize(light - direction)
    specular = dx.pow(dx.max(dx.dot(hit.normal, halfway), 0.0), 32.0)
    lit = albedo * (0.15 + 0.85 * lambert) + dx.vec3(0.6 * specular)
    sky = dx.vec3(0.25, 0.32, 0.45) + dx.vec3(0.35, 0.35, 0.3) * (0.5 + 0.5 * direction.y)
    colour = dx.vec3(*(dx.select(hit.hit, a, b) for a, b in zip(lit, sky, strict=True)))
    normal = dx.vec3(*(dx.select(hit.hit, n, 0.0) for n in hit.normal))
    depth = dx.select(hit.hit, hit.t, T_MAX) / T_MAX
    surface = dx.vec3(*(dx.select(hit.hit, a, b) for a, b in zip(albedo, sky, strict=True)))
    return colour, normal, depth, surface


@dx.program(params=PARAMS, axes=("x", "y"), size=(WIDTH, HEIGHT))
def gear(x, y, p):
    """A gear wheel of TEETH teeth and SPOKES spokes, ray-marched under a perspective camera
    orbiting it (yaw, pitch, distance) and spun about its axis by `spin`. Axes in pixels."""
    return shading(x, y, p)[0]


@dx.program(params=PARAMS, axes=("x", "y"), size=(WIDTH, HEIGHT))
def gear_normal_depth(x, y, p):
    """The gear's auxiliary features: the unit surface normal (0 off the gear) and the hit
    distance over T_MAX (1 off the gear)."""
    _, normal, depth, _ = shading(x, y, p)
    return dx.vec4(normal.x, normal.y, normal.z, depth)


@dx.program(params=PARAMS, axes=("x", "y"), size=(WIDTH, HEIGHT))
def gear_albedo(x, y, p):
    """The gear's surface colour before lighting (the sky colour off the gear)."""
    return shading(x, y, p)[3]


declare_auxiliary(
    gear,
    normal=(gear_normal_depth, (0, 1, 2)),
    depth=(gear_normal_depth, (3,)),
    albedo=(gear_albedo, (0, 1, 2)),
)
