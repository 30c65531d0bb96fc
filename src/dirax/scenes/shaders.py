"""The seven base shaders of the ch. 5 benchmark (Table 5.2), re-authored from the spec's
sketches (§5.1): bricks, checkerboard, circles, color_circles, fire, quadratic_sine, zigzag.

Part of `dirax.scenes`. Each shader maps the per-pixel `Features` (after parallax mapping) to
a linear RGB colour with Phong lighting (`shading.phong`); it is DSL code, so a scene program
is one graph from pixel to colour and every node of a shader can be smoothed and tuned.
Texture coordinates are in world units along the surface; the patterns repeat every 5 to 40
units, so they are many pixels wide near the camera and far below a pixel at the far end of
the plane or at the silhouettes of the curved geometries: that is where they alias.
"""

from __future__ import annotations

import dirax as dx
from dirax.scenes.harness import Features
from dirax.scenes.shading import gabor_noise, palette, phong

# --- bricks: 20 x 5 bricks in staggered rows, 0.5 mortar, colour lerped by noise ------------
BRICK = (20.0, 5.0)
MORTAR = 0.5
BRICK_DARK = (0.45, 0.12, 0.08)
BRICK_LIGHT = (0.78, 0.36, 0.22)
MORTAR_COLOR = (0.72, 0.7, 0.66)


def bricks(f: Features):
    """Bricks in a running bond (tiled with mod, so a plain fract tiling for the smoother)."""
    u, v = f.tex_coords.x, f.tex_coords.y
    w, h = BRICK
    row = dx.floor(v / h)
    # odd rows shift by half a brick: the sign of sin(π (row + 1/2)) is +1, -1, +1, ...
    odd = dx.sign(dx.sin((row + 0.5) * 3.141592653589793)) < 0.0
    su = dx.select(odd, u + w / 2, u)
    mu = su % w
    mv = v % h
    edge = dx.min(dx.min(mu, w - mu), dx.min(mv, h - mv))  # distance to the brick's border
    in_mortar = edge < MORTAR / 2
    grain = gabor_noise(dx.vec2(u, v * 4.0))  # streaks along the bricks
    shade = dx.clamp(0.5 + 0.3 * grain, 0.0, 1.0)
    brick = dx.mix(dx.vec3(*BRICK_DARK), dx.vec3(*BRICK_LIGHT), shade)
    albedo = dx.select(in_mortar, dx.vec3(*MORTAR_COLOR), brick)
    return phong(f, albedo, specular=0.25, shininess=25.0)


# --- checkerboard: period 20, greyscale, diffuse + specular 50 ------------------------------
CHECKER_PERIOD = 20.0


def checkerboard(f: Features):
    """A greyscale checkerboard of 10 x 10 squares."""
    u, v = f.tex_coords.x, f.tex_coords.y
    cu = dx.fract(u / CHECKER_PERIOD) >= 0.5
    cv = dx.fract(v / CHECKER_PERIOD) >= 0.5
    grey = dx.select(cu, dx.select(cv, 0.9, 0.1), dx.select(cv, 0.1, 0.9))
    return phong(f, dx.vec3(grey), specular=0.4, shininess=50.0)


# --- circles: discs of radius 25/3 in cells of 2 (r + gap), gap 5/3, diffuse only -----------
CIRCLE_RADIUS = 25.0 / 3.0
CIRCLE_GAP = 5.0 / 3.0
CIRCLE_CELL = 2.0 * (CIRCLE_RADIUS + CIRCLE_GAP)


def circles(f: Features):
    """Tiled greyscale discs (fract tiling, a sign indicator)."""
    local = (dx.fract(f.tex_coords / CIRCLE_CELL) - 0.5) * CIRCLE_CELL
    dist = dx.length(local)
    inside = 0.5 - 0.5 * dx.sign(dist - CIRCLE_RADIUS)
    grey = 0.15 + 0.75 * inside
    return phong(f, dx.vec3(grey))


# --- color circles: a radius per cell (floor of the cell index), colours across the plane ---
def color_circles(f: Features):
    """Aperiodic coloured discs: each cell's radius from its index, colour from position."""
    tex = f.tex_coords
    cell = dx.floor(tex / CIRCLE_CELL)
    local = (tex / CIRCLE_CELL - cell - 0.5) * CIRCLE_CELL
    dist = dx.length(local)
    wobble = dx.sin(cell.x * 1.7 + 2.0 * dx.cos(cell.y * 1.3)) * dx.cos(cell.y * 0.9 - cell.x)
    radius = CIRCLE_RADIUS * (0.7 + 0.3 * wobble)
    inside = 0.5 - 0.5 * dx.sign(dist - radius)
    hue = dx.vec3(
        0.55 + 0.4 * dx.sin(tex.x / 10.0),
        0.55 + 0.4 * dx.cos(tex.y / 10.0),
        0.55 + 0.4 * dx.sin((tex.x + tex.y) / 14.0 + 1.0),
    )
    albedo = dx.mix(dx.vec3(0.12, 0.1, 0.14), hue, inside)
    return phong(f, albedo, specular=0.3, shininess=25.0)


# --- fire: rising turbulence through a six-colour palette, animated --------------------------
FIRE_PALETTE = (
    (0.02, 0.0, 0.0),
    (0.35, 0.02, 0.0),
    (0.8, 0.12, 0.0),
    (1.0, 0.45, 0.02),
    (1.0, 0.8, 0.2),
    (1.0, 1.0, 0.85),
)
FIRE_COLUMN = 40.0  # flames repeat every 40 units across (mod)
FIRE_HEIGHT = 60.0  # and every 60 units along v (fract)
FIRE_OCTAVES = 8  # octaves of the flame turbulence
FLICKER_OCTAVES = 5  # and of the slower flicker that modulates its brightness
FIRE_RISE = 3.0  # cycles of the turbulence per unit of time


def _turbulence(u, v, t, octaves, scale0, rise):
    """Sum of |sin · sin| octaves, each domain-warped by the one before (faux fire)."""
    total, amp, warp = 0.0, 0.5, 0.0
    for k in range(octaves):
        scale = scale0 * 1.9**k
        a = (u + 3.0 * warp) * scale + 1.3 * k
        b = (v + 2.0 * warp) * scale * 0.7 - 6.2832 * rise * t * (1 + 0.3 * k)
        wave = dx.sin(a + 0.6 * dx.sin(b * 0.5)) * dx.sin(b + 0.4 * dx.cos(a * 0.7))
        warp = wave
        total = total + amp * dx.abs(wave)
        amp = amp * 0.55
    return total


def fire(f: Features):
    """Faux fire: flame tongues (column tiling with %, height tiling with fract) filled with
    animated turbulence, a slower flicker on top, coloured through a six-colour palette;
    emissive plus a little diffuse light."""
    u, v = f.tex_coords.x, f.tex_coords.y
    across = (u % FIRE_COLUMN) / FIRE_COLUMN - 0.5  # -0.5 .. 0.5 across a column
    along = dx.fract(v / FIRE_HEIGHT)  # 0 at the base of a flame, 1 at its top
    turb = _turbulence(u, v, f.time, FIRE_OCTAVES, 0.09, FIRE_RISE)
    flicker = _turbulence(u + 17.0, v * 0.5, f.time, FLICKER_OCTAVES, 0.03, 0.5 * FIRE_RISE)
    width = 0.5 * (1.0 - along) + 0.1
    flame = 1.0 - dx.abs(across) / width - 0.6 * along + 0.9 * (turb - 0.35)
    heat = dx.clamp(flame * (0.75 + 0.5 * flicker), 0.0, 1.0)
    color = palette(FIRE_PALETTE, heat)
    return color * 0.85 + phong(f, dx.vec3(0.15, 0.08, 0.05))


# --- quadratic sine: fract of a sine plus a time-varying quadratic, white to blue ----------
QSINE_SCALE = 6.0  # texture units per unit of the pattern's coordinates


def quadratic_sine(f: Features):
    """fract(0.2 sin(x + y) + 0.003 (a x² + b y² + c x y)), a, b, c moving with time, in a
    frame that turns slowly with time."""
    t = f.time
    turn = 0.4 * t
    cs, sn = dx.cos(turn), dx.sin(turn)
    u, v = f.tex_coords.x / QSINE_SCALE, f.tex_coords.y / QSINE_SCALE
    x = u * cs - v * sn
    y = u * sn + v * cs
    a = 1.0 + 0.5 * dx.sin(6.2832 * t)
    b = 0.7 + 0.3 * dx.cos(6.2832 * t)
    c = 0.4 * dx.sin(3.1416 * t + 0.5)
    value = dx.fract(0.2 * dx.sin(x + y) + 0.003 * (a * x * x + b * y * y + c * x * y))
    albedo = dx.mix(dx.vec3(1.0, 1.0, 1.0), dx.vec3(0.1, 0.25, 0.85), value)
    return phong(f, albedo, specular=0.3, shininess=25.0)


# --- zigzag: sign of a sine along a zigzag, colours blended by cosines ----------------------
def zigzag(f: Features):
    """Colourful zigzag stripes: 0.5 + 0.5 sign(sin(x + 0.8 sin y)) picks between two colour
    blends that drift with cos across the surface; specular 50."""
    x = f.tex_coords.x / 3.0
    y = f.tex_coords.y / 3.0
    zig = dx.abs(dx.fract(y / 6.0) - 0.5) * 12.0  # a triangle wave: the zigzag
    band = 0.5 + 0.5 * dx.sign(dx.sin(x + 0.8 * dx.sin(y) + zig))
    # thin stripes along the wide ones, running the other way
    fine = 0.5 + 0.5 * dx.sign(dx.sin(2.3 * x + 1.1 * dx.sin(0.7 * y) - 2.0 * zig))
    s = 0.5 + 0.5 * dx.cos(x / 9.0)
    r = 0.5 + 0.5 * dx.cos(y / 7.0 + 1.0)
    q = 0.5 + 0.5 * dx.cos((x + y) / 11.0)
    warm = dx.mix(dx.vec3(0.95, 0.35, 0.1), dx.vec3(0.95, 0.8, 0.15), s)
    cool = dx.mix(dx.vec3(0.1, 0.3, 0.8), dx.vec3(0.15, 0.7, 0.55), r)
    accent = dx.mix(dx.vec3(0.6, 0.15, 0.55), dx.vec3(0.9, 0.9, 0.9), q)
    albedo = dx.mix(dx.mix(cool, accent, 0.35 * fine), warm, band)
    return phong(f, albedo, specular=0.35, shininess=50.0)


SHADER_FUNCTIONS = {
    "bricks": bricks,
    "checkerboard": checkerboard,
    "circles": circles,
    "color_circles": color_circles,
    "fire": fire,
    "quadratic_sine": quadratic_sine,
    "zigzag": zigzag,
}
