"""The `tf_raymarch` shader: the TF logo of `tf_raycast`, drawn by sphere tracing, 31 parameters.

A built-in program on top of the pipeline (dissertation §3.4.1.4). The same camera, light,
colours and four tied boxes as `tf_raycast` (same parameters, defaults, ranges and scales), but
the geometry is a signed distance function: each box is the intersection of six half-spaces,
max over the axes of |q - c| - h, and the logo is their union, a min. `dx.raymarch` traces it
in 64 steps along the orthographic camera's rays; the normal is the SDF's gradient at the hit.
The loop's gradient is the implicit-function-theorem rule (silhouettes by Eq. 3.6, the box
edges, which are CSG creases, by Eq. 3.10), so random variables are off for every parameter
the loop depends on (`raymarch_params`): camera and boxes. `build(gradient="unrolled")` gives
the same picture differentiated through the unrolled loop instead.
"""

from __future__ import annotations

import dirax as dx
from dirax.shaders.tf_raycast import PARAMS, boxes, rotate
from dirax.shaders.tf_raycast import SIZE as RAYCAST_SIZE

SIZE = RAYCAST_SIZE
STEPS = 64
T_MAX = 30.0  # the camera sits about 10 units from the logo

# every parameter that moves a ray or a box: the loop depends on these (no random variables)
RAYMARCH_PARAMS = (
    "scale",
    "cam_origin",
    "cam_angles",
    "box0_center",
    "box0_half",
    "box1_half",
    "box1_dz",
    "box2_half",
    "box3_half",
    "box3_dy",
)


def logo_sdf(p):
    """The union of the four boxes (dx vectors from `tf_raycast.boxes`) as an SDF of q."""

    def sdf(q):
        dist = None
        for center, half in boxes(p):
            a = dx.abs(q - center) - half
            box = dx.max(dx.max(a.x, a.y), a.z)
            dist = box if dist is None else dx.min(dist, box)
        return dist

    return sdf


def build(steps: int = STEPS, gradient: str = "implicit") -> dx.Program:
    """The shader with `steps` sphere-tracing steps; gradient "implicit" (the loop rule) or
    "unrolled" (the general rules through every iteration)."""

    @dx.program(
        params=PARAMS,  # with tf_raycast's init ranges and scales
        axes=("x", "y"),
        name="tf_raymarch",
        size=SIZE,
        raymarch_params=RAYMARCH_PARAMS,
    )
    def tf_raymarch(x, y, p):
        """A TF logo of four boxes, sphere-traced under an orthographic camera and lit by one
        directional light. Parameters as `tf_raycast`: scale (vec2, world units per pixel),
        cam_origin (the ray origin at the image centre), cam_angles (yaw, pitch, roll), the
        light (light_angles: azimuth, elevation; ambient and diffuse RGB: a face's colour is
        ambient + diffuse * max(<normal, light>, 0), clamped with a select) and the boxes
        (box0_center, box0_half free; box1_half, box1_dz, box2_half, box3_half, box3_dy tied
        to them). White where nothing is hit. Axes x, y in pixels, y down; 640x640."""
        angles = (p.cam_angles.x, p.cam_angles.y, p.cam_angles.z)
        right = dx.vec3(*rotate((1.0, 0.0, 0.0), angles))
        up = dx.vec3(*rotate((0.0, 1.0, 0.0), angles))
        forward = dx.vec3(*rotate((0.0, 0.0, 1.0), angles))
        origin = p.cam_origin + right * ((x - SIZE[0] / 2) * p.scale.x)
        origin = origin + up * ((SIZE[1] / 2 - y) * p.scale.y)
        hit = dx.raymarch(logo_sdf(p), origin, forward, steps=steps, t_max=T_MAX, gradient=gradient)
        az, el = p.light_angles.x, p.light_angles.y
        light = dx.vec3(dx.cos(el) * dx.sin(az), dx.sin(el), -dx.cos(el) * dx.cos(az))
        lambert = dx.dot(hit.normal, light)
        shade = p.ambient + p.diffuse * dx.select(lambert > 0.0, lambert, 0.0)
        return dx.select(hit.hit, shade, dx.vec3(1.0))

    return tf_raymarch


tf_raymarch = build()
