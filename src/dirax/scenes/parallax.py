"""Parallax mapping of the benchmark (spec §5.1): none, spherical bumps, animated ripples.

Part of `dirax.scenes`: DSL code between the harness's `Features` and the shader. A height
field h(u, v) (texture units, above the surface) displaces the texture coordinates with the
"safer" parallax formula of Szirmay-Kalos & Umenhoffer (2008, §4.1.4), which scales the
offset by the z component of the height field's normal instead of dividing by the viewing
angle (that division explodes at grazing angles):

    tex' = tex + h(tex) N'_z(tex) v.xy,    v = the unit view vector in tangent space (T, B, N)

taken in two steps (the second reads h and N' at the first estimate, as iterative parallax
mapping does, which keeps bump edges in place at oblique views). The shader is lit with the
height field's normal at the final tex', turned back to world space, and darkened in the
height field's hollows (`Features.occlusion`). All of it is ordinary program code, smoothed
and tuned like the shader (Table 5.2 counts it).

- bumps: fract-tiled hemispheres, BUMP_PERIOD texture units apart, h = s √max(1 - |c|², 1e-5)
  in cell units c ∈ [-1, 1)² (scaled to texture units), flat between them.
- ripples: h = (L / 3) sin(3 r / L - 15 t), r the distance from the texture origin: rings of
  wavelength 2πL / 3 moving outwards with time.
"""

from __future__ import annotations

import dirax as dx
from dirax.scenes.harness import Features

BUMP_PERIOD = 8.0  # texture units between bump centres
BUMP_HEIGHT = 0.6  # height of a bump over its radius
RIPPLE_SCALE = 6.0  # L: wavelength 2πL/3 ≈ 12.6 texture units
RIPPLE_SPEED = 15.0


def _to_tangent(f: Features, v):
    return dx.vec3(dx.dot(v, f.tangent), dx.dot(v, f.bitangent), dx.dot(v, f.normal))


def _to_world(f: Features, n):
    return f.tangent * n.x + f.bitangent * n.y + f.normal * n.z


def _displace(f: Features, surface, occlusion) -> Features:
    """tex' = tex + h N'_z v.xy (the safer offset) twice, then the normal at tex'."""
    view = _to_tangent(f, f.viewer_dir)
    tex = f.tex_coords
    for _ in range(2):
        height, normal = surface(tex, f.time)
        tex = f.tex_coords + view.xy * (height * normal.z)
    height, normal = surface(tex, f.time)
    return f.with_surface(tex, dx.normalize(_to_world(f, normal)), occlusion(height))


def _bump(tex, t):
    """(height in texture units, unit normal in tangent space) of the bump field at `tex`."""
    radius = BUMP_PERIOD / 2
    c = (dx.fract(tex / BUMP_PERIOD) - 0.5) * 2.0
    r2 = dx.dot(c, c)
    h = dx.sqrt(dx.max(1.0 - r2, 1e-5))
    inside = r2 < 1.0
    # height H = s R h(c): N' ∝ (-∂H/∂u, -∂H/∂v, 1) = (s c / h, 1) ∝ (s c, h); flat outside
    slope = dx.vec3(c.x * BUMP_HEIGHT, c.y * BUMP_HEIGHT, h)
    normal = dx.select(inside, dx.normalize(slope), dx.vec3(0.0, 0.0, 1.0))
    return h * (BUMP_HEIGHT * radius), normal


def _ripple(tex, t):
    """(height, unit tangent-space normal) of the ripples at `tex` and time t."""
    r = dx.sqrt(tex.x * tex.x + tex.y * tex.y + 1e-4)
    phase = r * (3.0 / RIPPLE_SCALE) - RIPPLE_SPEED * t
    height = dx.sin(phase) * (RIPPLE_SCALE / 3.0)
    # ∂h/∂u = cos(phase) u / r, so N' ∝ (-cos(phase) u / r, -cos(phase) v / r, 1)
    g = dx.cos(phase) / r
    normal = dx.normalize(dx.vec3(-g * tex.x, -g * tex.y, 1.0))
    return height, normal


def none(f: Features) -> Features:
    return f


def bumps(f: Features) -> Features:
    top = BUMP_HEIGHT * BUMP_PERIOD / 2
    return _displace(f, _bump, lambda h: 0.55 + 0.45 * h / top)


def ripples(f: Features) -> Features:
    amplitude = RIPPLE_SCALE / 3.0
    return _displace(f, _ripple, lambda h: 0.8 + 0.2 * h / amplitude)


PARALLAX_FUNCTIONS = {"none": none, "bumps": bumps, "ripples": ripples}
