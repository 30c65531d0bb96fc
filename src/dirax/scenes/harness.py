"""The rendering harness of the ch. 5 benchmark: camera, geometry, per-pixel shading features.

Sits on top of the pipeline beside `dirax.shaders`: everything here is DSL code (`dirax`
functions on traced values) that runs inside a scene program's trace, before the shader. From
the pixel axes x, y (pixels of a 480 x 320 layout, y down) and the `time` parameter it casts
one camera ray per pixel, intersects it analytically with the geometry and returns the
`Features` a shader reads (spec §5.1): position, texture coordinates, normal, tangent frame,
light and viewer directions, time, and the hit mask.

Smoothing (spec §5.1, §8 item 18). On the plane the features are rational functions of the
pixel coordinates (the ray direction is affine in x, y; s = -50 / d_z), and the smoothing
transform's own rules propagate σ through them; measured against 16 x 16 supersampling they
do a little better than linearising (E[1/d_z] is not 1/E[d_z]), so the plane marks nothing.
On the curved geometries the features come through a square root that is singular at the
silhouette, atan2 (no closed-form rule) and normalisations, so the harness marks them for the
transform (`Marks`, which become the program's `smooth_rules`): each feature component is
"linear", i.e. its mean is the value at the pixel centre and its variance
σ_f² = Σ_j (∂f/∂x_j)² σ_j² (forward-mode derivatives along x and y, σ_t = 0), and the hit
mask is "exact", so silhouettes are never smoothed and a pixel off the geometry is the
background exactly. The intersection arithmetic above those features is then never smoothed
at all (`transforms.smooth.needed_nodes`).

Geometries: `plane` (z = 0, camera at (0, 0, 50) looking down towards the horizon, turning
about z with time; the horizon stays above the image so texture coordinates stay moderate),
`sphere` (radius 90) and `hyperboloid` (one sheet, x² + y² - z² = 50²), both seen by a camera
orbiting the z axis with time. Missed rays get finite stand-in features (the discriminant is
replaced by 1), so the background select never multiplies a NaN.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import dirax as dx

LAYOUT = (480, 320)  # the picture is laid out in pixels of this size (spec §5.1)
FOCAL = 330.0  # focal length in layout pixels: 52 degrees of vertical field of view

PLANE_EYE_HEIGHT = 50.0
PLANE_PITCH = 0.487  # radians below the horizon: the top row meets the plane ~1400 units away
PLANE_YAW = (0.9, 0.5)  # yaw = a + b t (radians): the light's highlight is in view
PLANE_LIGHT = (0.3, 0.8, 1.0)  # normalised in the program
CURVED_LIGHT = (-0.3, -0.5, 1.0)

SPHERE_RADIUS = 90.0
SPHERE_DISTANCE = 220.0
SPHERE_ELEVATION = 0.0  # the texture's poles sit on the silhouette, its seam at the back
HYPERBOLOID_WAIST = 50.0
HYPERBOLOID_DISTANCE = 220.0
HYPERBOLOID_ELEVATION = 0.12
ORBIT_YAW = (-2.45, 0.7)  # yaw = a + b t: the camera looks at the lit side (the light's azimuth)
SEAM_YAW = -2.1 + 3.141592653589793  # longitude ±π of the texture: behind the object


@dataclass(frozen=True)
class Features:
    """What a shader reads at one pixel (vectors are dx.Vec, scalars traced values)."""

    position: dx.Vec  # the hit point, world units
    tex_coords: dx.Vec  # (u, v), world units along the surface
    normal: dx.Vec  # unit, outwards
    tangent: dx.Vec  # unit, along u
    bitangent: dx.Vec  # unit, along v (normal x tangent)
    light_dir: dx.Vec  # unit, towards the light
    viewer_dir: dx.Vec  # unit, towards the eye
    time: dx.Expr | float  # the `time` parameter, t in [0, 1]
    occlusion: dx.Expr | float = 1.0  # ambient occlusion of a parallax height field (1: none)

    def with_surface(self, tex_coords: dx.Vec, normal: dx.Vec, occlusion=1.0) -> Features:
        """The same pixel with displaced texture coordinates, a perturbed normal and the
        height field's occlusion."""
        return Features(
            self.position,
            tex_coords,
            normal,
            self.tangent,
            self.bitangent,
            self.light_dir,
            self.viewer_dir,
            self.time,
            occlusion,
        )


@dataclass
class Marks:
    """Node ids recorded while tracing: feature components ("linear") and the mask ("exact")."""

    rules: dict[int, str] = field(default_factory=dict)

    def mark(self, rule: str, *values) -> None:
        for value in values:
            items = value.items if isinstance(value, dx.Vec) else (value,)
            for item in items:
                if isinstance(item, dx.Expr) and item.node.src:  # leaves take no rule
                    self.rules[item.node.id] = rule


@dataclass(frozen=True)
class Surface:
    """A geometry's answer for one ray: the features and the hit mask (None: always hit)."""

    features: Features
    hit: object = None


def _layout_coords(x, y, size):
    """Pixel axes of a `size` render -> pixels of the 480 x 320 layout (same picture)."""
    sx, sy = LAYOUT[0] / size[0], LAYOUT[1] / size[1]
    return x * sx, y * sy


def camera_ray(x, y, size, forward, right, up):
    """The (unnormalised) direction through pixel (x, y): F forward + dx right + dy up."""
    lx, ly = _layout_coords(x, y, size)
    return forward * FOCAL + right * (lx - LAYOUT[0] / 2) + up * (LAYOUT[1] / 2 - ly)


def plane(x, y, t, size, marks: Marks) -> Surface:
    """The plane z = 0 seen from (0, 0, 50), looking down PLANE_PITCH, yaw turning with t."""
    yaw = PLANE_YAW[0] + PLANE_YAW[1] * t
    cp, sp = math.cos(PLANE_PITCH), math.sin(PLANE_PITCH)
    forward = dx.vec3(cp * dx.cos(yaw), cp * dx.sin(yaw), -sp)
    right = dx.vec3(dx.sin(yaw), -dx.cos(yaw), 0.0)
    up = dx.vec3(sp * dx.cos(yaw), sp * dx.sin(yaw), cp)
    eye = dx.vec3(0.0, 0.0, PLANE_EYE_HEIGHT)
    d = camera_ray(x, y, size, forward, right, up)
    s = -PLANE_EYE_HEIGHT / d.z  # d.z < 0 on every row: the horizon is above the image
    position = eye + d * s
    tex = position.xy
    viewer = dx.normalize(eye - position)
    features = Features(
        position,
        tex,
        dx.vec3(0.0, 0.0, 1.0),
        dx.vec3(1.0, 0.0, 0.0),
        dx.vec3(0.0, 1.0, 0.0),
        dx.normalize(dx.vec3(*PLANE_LIGHT)),
        viewer,
        t,
    )
    return Surface(features)


def _orbit(t, distance, elevation):
    """Eye on a circle about the z axis (yaw from ORBIT_YAW), looking at the origin."""
    yaw = ORBIT_YAW[0] + ORBIT_YAW[1] * t
    ce, se = math.cos(elevation), math.sin(elevation)
    eye = dx.vec3(distance * ce * dx.cos(yaw), distance * ce * dx.sin(yaw), distance * se)
    forward = dx.vec3(-ce * dx.cos(yaw), -ce * dx.sin(yaw), -se)
    right = dx.vec3(-dx.sin(yaw), dx.cos(yaw), 0.0)
    up = dx.vec3(-se * dx.cos(yaw), -se * dx.sin(yaw), ce)
    return eye, forward, right, up


def _quadric(x, y, t, size, marks, q, k, distance, elevation, tex_of) -> Surface:
    """The nearer root of Σ q_i p_i² = k along the ray; q = (1, 1, ±1), camera outside.

    With A = Σ q d², B = Σ q o d, C = Σ q o² - k: p = o + s d with s = (-B - √(B² - AC)) / A
    (A > 0 for every ray of these cameras). The hit mask is B² - AC > 0."""
    eye, forward, right, up = _orbit(t, distance, elevation)
    d = camera_ray(x, y, size, forward, right, up)
    qd = dx.vec3(q[0] * d.x, q[1] * d.y, q[2] * d.z)
    a = dx.dot(qd, d)
    b = dx.dot(qd, eye)
    c = dx.dot(dx.vec3(q[0] * eye.x, q[1] * eye.y, q[2] * eye.z), eye) - k
    disc = b * b - a * c
    hit = disc > 0.0
    root = dx.sqrt(dx.select(hit, disc, 1.0))  # a finite stand-in where the ray misses
    s = (-b - root) / a
    position = eye + d * s
    normal = dx.normalize(dx.vec3(q[0] * position.x, q[1] * position.y, q[2] * position.z))
    tangent = dx.normalize(dx.vec3(-position.y, position.x, 0.0))
    bitangent = dx.cross(normal, tangent)
    tex = tex_of(position)
    viewer = dx.normalize(eye - position)
    marks.mark("linear", position, tex, normal, tangent, bitangent, viewer)
    marks.mark("exact", hit)
    light = dx.normalize(dx.vec3(*CURVED_LIGHT))
    features = Features(position, tex, normal, tangent, bitangent, light, viewer, t)
    return Surface(features, hit)


def _longitude(p):
    """atan2 about the z axis, measured so that its ±π seam lies behind the object."""
    c, s = -math.cos(SEAM_YAW), -math.sin(SEAM_YAW)  # the direction of longitude 0
    return dx.atan2(p.y * c - p.x * s, p.x * c + p.y * s)


def _sphere_tex(p):
    # (R longitude, R latitude): world units along the surface, seam at longitude ±π (the back)
    lon = _longitude(p)
    lat = dx.atan2(p.z, dx.sqrt(p.x * p.x + p.y * p.y))
    return dx.vec2(lon * SPHERE_RADIUS, lat * SPHERE_RADIUS)


def _hyperboloid_tex(p):
    # (waist longitude, height)
    return dx.vec2(_longitude(p) * HYPERBOLOID_WAIST, p.z)


def sphere(x, y, t, size, marks: Marks) -> Surface:
    r2 = SPHERE_RADIUS**2
    return _quadric(
        x, y, t, size, marks, (1, 1, 1), r2, SPHERE_DISTANCE, SPHERE_ELEVATION, _sphere_tex
    )


def hyperboloid(x, y, t, size, marks: Marks) -> Surface:
    a2 = HYPERBOLOID_WAIST**2
    return _quadric(
        x,
        y,
        t,
        size,
        marks,
        (1, 1, -1),
        a2,
        HYPERBOLOID_DISTANCE,
        HYPERBOLOID_ELEVATION,
        _hyperboloid_tex,
    )


GEOMETRY_FUNCTIONS = {"plane": plane, "sphere": sphere, "hyperboloid": hyperboloid}
