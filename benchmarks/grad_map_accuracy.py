"""Per-pixel accuracy of Aδ gradient maps against exact edge-length references (issue 21).

For a region R with a jump J across its boundary (1 inside, 0 outside here), the derivative
of a pixel's box integral is the boundary integral

    d/dθ ∫_box f dA = J ∫_{∂R ∩ box} v_n ds,

v_n the outward normal speed of the boundary under θ. The references below compute it per
pixel without finite differences: every boundary piece (a segment, a circular arc) is cut at
the pixel grid lines, and each sub-piece, which lies in one pixel, is integrated with 8-point
Gauss-Legendre (exact for the polynomials v_n is on segments; to rounding on arcs, where v_n
is a trigonometric polynomial of degree 1). The ray-marched sphere is seen through an
orthographic camera of one world unit per pixel, so its silhouette is the circle of its
radius exactly.

Scenes: an axis-aligned and a rotated rectangle, a disk, a ring (two circles) and a
ray-marched sphere. For each parameter it prints the per-pixel relative L1 error
sum |map - ref| / sum |ref| and the relative error of the image sum, for both assignments.

    python benchmarks/grad_map_accuracy.py [--size 64] [--backend numpy] [--json out.json]

`--metric circle ring rectangle` instead runs benchmarks/gradient_error.py (the §2.9 metric)
on those shaders with Aδ's root-weighted assignment (its own runs use the averaging).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass

import numpy as np

import dirax as dx

GAUSS_X, GAUSS_W = np.polynomial.legendre.leggauss(8)


def _integrate_pieces(ref, points, weights, speeds):
    """Add weights * speeds into the pixels holding `points` ((n, 2) x, y)."""
    h, w = ref.shape
    i = np.floor(points[:, 0]).astype(int)
    j = np.floor(points[:, 1]).astype(int)
    ok = (i >= 0) & (i < w) & (j >= 0) & (j < h)
    np.add.at(ref, (j[ok], i[ok]), (weights * speeds)[ok])


def _cuts(a, b):
    """The parameters in (0, 1) where a + u (b - a) crosses an integer x or y."""
    out = [0.0, 1.0]
    for k in range(2):
        lo, hi = sorted((a[k], b[k]))
        for line in np.arange(np.ceil(lo), np.floor(hi) + 1):
            if b[k] != a[k]:
                out.append((line - a[k]) / (b[k] - a[k]))
    return np.unique(np.clip(out, 0.0, 1.0))


def segment_reference(ref, a, b, normal_speed):
    """Add ∫ v_n ds over the segment a -> b; normal_speed(points) -> v_n."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    cuts = _cuts(a, b)
    u0, u1 = cuts[:-1], cuts[1:]
    u = (u0[:, None] + u1[:, None]) / 2 + (u1 - u0)[:, None] / 2 * GAUSS_X[None, :]
    wts = (u1 - u0)[:, None] / 2 * GAUSS_W[None, :] * np.linalg.norm(b - a)
    pts = a + u.reshape(-1, 1) * (b - a)
    _integrate_pieces(ref, pts, wts.ravel(), normal_speed(pts))


def circle_reference(ref, centre, radius, normal_speed):
    """Add ∫ v_n ds over the circle; normal_speed(points, unit outward radial) -> v_n."""
    cx, cy = centre
    angles = [0.0, 2 * np.pi]
    for k, c in ((0, cx), (1, cy)):
        for line in np.arange(np.ceil(c - radius), np.floor(c + radius) + 1):
            s = np.clip((line - c) / radius, -1.0, 1.0)
            base = np.arccos(s) if k == 0 else np.arcsin(s)
            pair = (base, -base) if k == 0 else (base, np.pi - base)
            angles.extend(np.mod(pair, 2 * np.pi))
    cuts = np.unique(angles)
    a0, a1 = cuts[:-1], cuts[1:]
    phi = (a0[:, None] + a1[:, None]) / 2 + (a1 - a0)[:, None] / 2 * GAUSS_X[None, :]
    wts = ((a1 - a0)[:, None] / 2 * GAUSS_W[None, :] * radius).ravel()
    radial = np.stack([np.cos(phi.ravel()), np.sin(phi.ravel())], axis=1)
    pts = np.asarray(centre) + radius * radial
    _integrate_pieces(ref, pts, wts, normal_speed(pts, radial))


# ---- scenes -----------------------------------------------------------------------------


@dx.program(
    params={
        "cx": dx.param(32.0, lo=0.0, hi=64.0),
        "cy": dx.param(32.0, lo=0.0, hi=64.0),
        "width": dx.param(30.0, lo=1.0, hi=64.0),
        "height": dx.param(20.0, lo=1.0, hi=64.0),
        "angle": dx.param(0.0, lo=-3.2, hi=3.2),
    },
    axes=("x", "y"),
)
def box(x, y, p):
    """1 inside a width x height rectangle centred at (cx, cy), turned by `angle`."""
    c, s = dx.cos(p.angle), dx.sin(p.angle)
    u = (x - p.cx) * c + (y - p.cy) * s
    v = -(x - p.cx) * s + (y - p.cy) * c
    inside = (u > -p.width * 0.5) & (u < p.width * 0.5) & (v > -p.height * 0.5)
    inside = inside & (v < p.height * 0.5)
    return dx.select(inside, 1.0, 0.0)


@dx.program(
    params={
        "cx": dx.param(32.0, lo=0.0, hi=64.0),
        "cy": dx.param(32.0, lo=0.0, hi=64.0),
        "r": dx.param(20.0, lo=1.0, hi=64.0),
        "stroke": dx.param(6.0, lo=0.0, hi=64.0),
    },
    axes=("x", "y"),
)
def ring(x, y, p):
    """1 within stroke/2 of the circle of radius r (a ring); stroke >= 2 r gives a disk."""
    dist = dx.length(dx.vec2(x - p.cx, y - p.cy))
    inside = (dist < p.r + p.stroke * 0.5) & (dist > p.r - p.stroke * 0.5)
    return dx.select(inside, 1.0, 0.0)


@dx.program(
    params={
        "cx": dx.param(64.0, lo=0.0, hi=128.0),
        "cy": dx.param(64.0, lo=0.0, hi=128.0),
        "r": dx.param(30.0, lo=1.0, hi=60.0),
    },
    axes=("x", "y"),
)
def sphere(x, y, p):
    """A ray-marched sphere of radius r, orthographic camera, one world unit per pixel."""
    o, d = dx.vec3(x, y, -100.0), dx.vec3(0.0, 0.0, 1.0)
    centre = dx.vec3(p.cx, p.cy, 0.0)
    h = dx.raymarch(lambda q: dx.length(q - centre) - p.r, o, d, steps=64, t_max=200.0)
    return dx.select(h.hit, 1.0, 0.0)


def box_reference(shape, values, name):
    """Exact per-pixel d/d name of the box's pixel integrals."""
    cx, cy, w, h, ang = (values[k] for k in ("cx", "cy", "width", "height", "angle"))
    c, s = np.cos(ang), np.sin(ang)
    e_u, e_v = np.array([c, s]), np.array([-s, c])
    centre = np.array([cx, cy])
    ref = np.zeros(shape)
    for normal, half_len, off, tangent in (
        (e_u, w / 2, h / 2, e_v),
        (-e_u, w / 2, h / 2, e_v),
        (e_v, h / 2, w / 2, e_u),
        (-e_v, h / 2, w / 2, e_u),
    ):
        mid = centre + normal * half_len
        a, b = mid - tangent * off, mid + tangent * off

        def speed(pts, normal=normal):
            if name in ("cx", "cy"):
                return np.full(len(pts), normal[0 if name == "cx" else 1])
            if name == "width":
                return np.full(len(pts), 0.5 * abs(normal @ e_u))
            if name == "height":
                return np.full(len(pts), 0.5 * abs(normal @ e_v))
            # angle: a point p moves with (p - c) turned by +90 degrees
            rel = pts - centre
            return -rel[:, 1] * normal[0] + rel[:, 0] * normal[1]

        segment_reference(ref, a, b, speed)
    return ref


def ring_reference(shape, values, name):
    cx, cy, r, stroke = (values[k] for k in ("cx", "cy", "r", "stroke"))
    ref = np.zeros(shape)
    # (radius, outward sign, d radius / d r, d radius / d stroke as a normal speed)
    circles = ((r + stroke / 2, 1.0, 1.0, 0.5), (r - stroke / 2, -1.0, -1.0, 0.5))
    for radius, sign, dr, dstroke in circles:
        if radius <= 0:
            continue

        def speed(pts, radial, sign=sign, dr=dr, dstroke=dstroke):
            if name == "cx":
                return sign * radial[:, 0]
            if name == "cy":
                return sign * radial[:, 1]
            return np.full(len(pts), dr if name == "r" else dstroke)

        circle_reference(ref, (cx, cy), radius, speed)
    return ref


def disk_reference(shape, values, name):
    return ring_reference(shape, {**values, "stroke": 2 * values["r"]}, name)


def sphere_reference(shape, values, name):
    ref = np.zeros(shape)

    def speed(pts, radial):
        if name == "cx":
            return radial[:, 0]
        if name == "cy":
            return radial[:, 1]
        return np.ones(len(pts))

    circle_reference(ref, (values["cx"], values["cy"]), values["r"], speed)
    return ref


@dataclass(frozen=True)
class Scene:
    name: str
    program: dx.Program
    size: int
    values: dict
    params: tuple[str, ...]
    reference: object


def scenes(size: int) -> list[Scene]:
    mid = size / 2 + 0.3
    disk_values = {"cx": mid, "cy": size / 2 - 0.2, "r": 0.31 * size, "stroke": 0.62 * size}
    ring_values = {"cx": mid, "cy": size / 2 - 0.2, "r": 0.31 * size, "stroke": 0.1 * size}
    rect = {"cx": mid, "cy": size / 2 - 0.4, "width": 0.47 * size, "height": 0.33 * size}
    return [
        Scene("rectangle", box, size, {**rect, "angle": 0.0}, ("cx", "width"), box_reference),
        Scene(
            "rotated rectangle",
            box,
            size,
            {**rect, "angle": 0.5},
            ("cx", "width", "angle"),
            box_reference,
        ),
        Scene("disk", ring, size, disk_values, ("cx", "r"), disk_reference),
        Scene("ring", ring, size, ring_values, ("cx", "r", "stroke"), ring_reference),
        Scene(
            "sphere (ray-marched)",
            sphere,
            128,
            {"cx": 64.3, "cy": 63.8, "r": 30.0},
            ("cx", "r"),
            sphere_reference,
        ),
    ]


def measure(scene: Scene, backend: str, assignments) -> list[dict]:
    shape = (scene.size, scene.size)
    rows = []
    for name in scene.params:
        ref = scene.reference(shape, scene.values, name)
        row = {"scene": scene.name, "param": name, "ref_sum": float(ref.sum())}
        for assignment in assignments:
            start = time.perf_counter()
            gmap = scene.program.gradient_map(
                scene.values, name, scene.size, scene.size, backend=backend, assignment=assignment
            )
            gmap = np.asarray(gmap, np.float64)
            row[assignment] = {
                "l1": float(np.abs(gmap - ref).sum() / np.abs(ref).sum()),
                # of sum |ref|: a translation's reference sums to ~0
                "sum_error": float(abs(gmap.sum() - ref.sum()) / np.abs(ref).sum()),
                "sum": float(gmap.sum()),
                "seconds": time.perf_counter() - start,
            }
            # 4x4 binning: whether only the placement is off
            h = scene.size // 4
            binned = np.abs(
                gmap.reshape(h, 4, h, 4).sum((1, 3)) - ref.reshape(h, 4, h, 4).sum((1, 3))
            )
            row[assignment]["l1_binned4"] = float(binned.sum() / np.abs(ref).sum())
        rows.append(row)
    return rows


def metric_with_root(shaders) -> int:
    """benchmarks/gradient_error.py on `shaders`, every Aδ graph built with assignment="root"
    (the metric builds its AdeltaOptions itself; this swaps in the root-weighted default)."""
    import functools

    import gradient_error

    from dirax.optimize import metrics
    from dirax.transforms.adelta import AdeltaOptions

    metrics.AdeltaOptions = functools.partial(AdeltaOptions, assignment="root")
    return gradient_error.main(["--shaders", *shaders, "--out", "out/benchmarks/root"])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=64, help="planar scenes' size (default 64)")
    parser.add_argument("--backend", default="jax", choices=("jax", "numpy"))
    parser.add_argument("--json", help="write every number here")
    parser.add_argument("--metric", nargs="+", help="run the §2.9 metric with root assignment")
    args = parser.parse_args(argv)
    if args.metric:
        return metric_with_root(args.metric)
    assignments = ("average", "root")
    rows = []
    for scene in scenes(args.size):
        rows.extend(measure(scene, args.backend, assignments))
    header = (
        "| scene | param | L1 average | L1 root | 4x4-binned L1 avg / root | sum error avg / root |"
    )
    print(header)
    print("|---|---|---|---|---|---|")
    for r in rows:
        a, b = r["average"], r["root"]
        print(
            f"| {r['scene']} | {r['param']} | {a['l1']:.1%} | {b['l1']:.1%} | "
            f"{a['l1_binned4']:.1%} / {b['l1_binned4']:.1%} | "
            f"{a['sum_error']:.2%} / {b['sum_error']:.2%} |"
        )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
