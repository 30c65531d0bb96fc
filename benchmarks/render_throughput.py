"""Render throughput of the built-in `olympic_rings` shader: dirax JAX vs hand-written peers.

The dirax function is `jax_backend.lower(compile_graph(olympic_rings), (W, H))`, called with
the default parameter dict from `resolve` (NumPy arrays, as `Program.render` passes them). Its
peers, timed in the same run and round-robin so machine noise hits all alike:

  hand JAX, per channel   the same math in jax.numpy, one (H, W) array per colour channel
                          (the structure of the dirax IR, which is scalarised)
  hand JAX, (H, W, 3)     the same math written the natural jax.numpy way, colour as a last axis
  hand NumPy              the same math in NumPy, float32, whole frame at once
  dirax NumPy reference   `numpy_ref.evaluate` (the reference interpreter, tiled)

and diagnostic variants for two proposed backend changes: the dirax fields stacked into one
(C, H, W) array with `jnp.stack(fields, 0)` inside one jit (one output instead of one per
channel), and `packed_lowering`, a prototype that lowers the same dirax graph with the
channels packed along a trailing axis. Every JAX case runs again with params pre-placed on
the device as float32, to separate parameter passing from compute.
All images are checked to agree (max |diff| <= --tol) before anything is timed. A small
table of the compiled HLO (fusions, compares, outputs) shows how XLA scheduled each variant.

    python benchmarks/render_throughput.py            # default 960x640, 30 JAX / 5 NumPy repeats
    python benchmarks/render_throughput.py --quick    # smoke run
    python benchmarks/render_throughput.py --write-results   # also update RESULTS.md
"""

from __future__ import annotations

import argparse
import re
import sys

import common
import jax
import jax.numpy as jnp
import numpy as np

from dirax.backends import jax as jax_backend
from dirax.backends import numpy_ref
from dirax.compile import compile_graph
from dirax.dsl.params import resolve
from dirax.ir.graph import topo_order
from dirax.ir.ops import DType, Op
from dirax.shaders.olympic_rings import N_RINGS, olympic_rings

GOAL = 0.9  # dirax throughput / hand-written JAX throughput


def hand_jax_channels(width: int, height: int):
    """Hand-written jax.numpy, one array per channel (mirrors the scalarised dirax IR)."""

    def render(p):
        x = jnp.arange(width, dtype=jnp.float32)[None, :] + 0.5
        y = jnp.arange(height, dtype=jnp.float32)[:, None] + 0.5
        p = {k: jnp.asarray(v, jnp.float32) for k, v in p.items()}
        channels = [jnp.float32(1.0)] * 3
        z_acc = jnp.float32(-1e4)
        for i in range(N_RINGS):
            cx, cy = p[f"ring{i}_center"][0], p[f"ring{i}_center"][1]
            radius = p[f"ring{i}_radius"][0]
            dx, dy = x - cx, y - cy
            dist = jnp.sqrt(dx * dx + dy * dy)
            z = dx * p[f"ring{i}_tilt"][0]
            drawn = (dist < radius) & (dist > radius * p[f"ring{i}_ratio"][0]) & (z > z_acc)
            color = p[f"ring{i}_color"]
            channels = [jnp.where(drawn, color[c], channels[c]) for c in range(3)]
            z_acc = jnp.where(drawn, z, z_acc)
        return [jnp.broadcast_to(c, (height, width)) for c in channels]

    return jax.jit(render)


def hand_jax_rgb(width: int, height: int):
    """Hand-written jax.numpy, colour as a trailing axis: returns (H, W, 3)."""

    def render(p):
        x = jnp.arange(width, dtype=jnp.float32)[None, :] + 0.5
        y = jnp.arange(height, dtype=jnp.float32)[:, None] + 0.5
        p = {k: jnp.asarray(v, jnp.float32) for k, v in p.items()}
        color = jnp.ones((height, width, 3), jnp.float32)
        z_acc = jnp.full((height, width), -1e4, jnp.float32)
        for i in range(N_RINGS):
            center, radius = p[f"ring{i}_center"], p[f"ring{i}_radius"][0]
            dx, dy = x - center[0], y - center[1]
            dist = jnp.sqrt(dx * dx + dy * dy)
            z = dx * p[f"ring{i}_tilt"][0]
            drawn = (dist < radius) & (dist > radius * p[f"ring{i}_ratio"][0]) & (z > z_acc)
            color = jnp.where(drawn[..., None], p[f"ring{i}_color"], color)
            z_acc = jnp.where(drawn, z, z_acc)
        return color

    return jax.jit(render)


def hand_numpy(width: int, height: int, p) -> np.ndarray:
    """Hand-written NumPy, float32, whole frame: returns (H, W, 3)."""
    f32 = np.float32
    x = np.arange(width, dtype=f32)[None, :] + f32(0.5)
    y = np.arange(height, dtype=f32)[:, None] + f32(0.5)
    p = {k: np.asarray(v, dtype=f32) for k, v in p.items()}
    color = np.ones((height, width, 3), f32)
    z_acc = np.full((height, width), -1e4, f32)
    for i in range(N_RINGS):
        center, radius = p[f"ring{i}_center"], p[f"ring{i}_radius"][0]
        dx, dy = x - center[0], y - center[1]
        dist = np.sqrt(dx * dx + dy * dy)
        z = dx * p[f"ring{i}_tilt"][0]
        drawn = (dist < radius) & (dist > radius * p[f"ring{i}_ratio"][0]) & (z > z_acc)
        color[drawn] = p[f"ring{i}_color"]
        np.copyto(z_acc, z, where=drawn)
    return color


def packed_lowering(graph, shape):
    """Prototype of a proposed backend change: lower the C channel outputs as one (H, W, C) array.

    The dirax IR is scalarised, so a vec3 `select` is three SELECT nodes sharing a condition.
    Here isomorphic nodes across channels are packed (as an SLP vectoriser does): a tuple of
    nodes with the same op becomes one jnp call over a trailing channel axis, a tuple of one
    shared node is its scalar value with a length-1 channel axis, a tuple of different leaves
    is stacked. Only what olympic_rings needs (CONST, AXIS, PARAM leaves, one tile) is covered.
    """
    width, height = shape

    def render(params):
        params = {k: jnp.asarray(v, jnp.float32).reshape(-1) for k, v in params.items()}
        x = jnp.arange(width, dtype=jnp.float32)[None, :] + 0.5
        y = jnp.arange(height, dtype=jnp.float32)[:, None] + 0.5
        scalar, packed = {}, {}

        def value(node):  # one node over the grid (iterative: sources before users)
            for n in topo_order((node,)):
                if n.id in scalar:
                    continue
                if n.op is Op.CONST:
                    v = jnp.asarray(n.arg, jnp.bool_ if n.dtype is DType.BOOL else jnp.float32)
                elif n.op is Op.AXIS:
                    v = (x, y)[n.arg]
                elif n.op is Op.PARAM:
                    v = params[n.arg[0]][n.arg[1]]
                else:
                    v = jax_backend.LOWERING[n.op](*[scalar[s.id] for s in n.src])
                scalar[n.id] = v
            return scalar[node.id]

        def pack(nodes):
            key = tuple(n.id for n in nodes)
            if key in packed:
                return packed[key]
            first = nodes[0]
            if all(n is first for n in nodes):
                out = jnp.asarray(value(first))[..., None]
            elif first.src and all(
                n.op is first.op and len(n.src) == len(first.src) for n in nodes
            ):
                srcs = [pack(tuple(n.src[k] for n in nodes)) for k in range(len(first.src))]
                out = jax_backend.LOWERING[first.op](*srcs)
            else:
                parts = [jnp.asarray(value(n)) for n in nodes]
                full = jnp.broadcast_shapes(*[q.shape for q in parts])
                out = jnp.stack([jnp.broadcast_to(q, full) for q in parts], axis=-1)
            packed[key] = out
            return out

        out = pack(tuple(graph.outputs))
        return jnp.broadcast_to(out, (height, width, len(graph.outputs))).astype(jnp.float32)

    return jax.jit(render)


def hlo_stats(jitted, *args) -> tuple[int, int, int]:
    """(fusions, compare ops, outputs) in the optimised HLO XLA compiled for `jitted`."""
    text = jitted.lower(*args).compile().as_text()
    entry = text[text.index("ENTRY") :]
    fusions = len(re.findall(r"= \S+ fusion\(", entry))
    header = entry.splitlines()[0]
    outputs = header.split("->", 1)[1].count("[")
    return fusions, text.count("compare("), outputs


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--width", type=int, default=960)
    parser.add_argument("--height", type=int, default=640)
    parser.add_argument("--repeats", type=int, default=30, help="timed calls per JAX variant")
    parser.add_argument("--numpy-repeats", type=int, default=5, help="timed calls per NumPy one")
    parser.add_argument("--warmup", type=int, default=3)
    parser.add_argument("--tol", type=float, default=1e-4, help="max |diff| between images")
    parser.add_argument("--quick", action="store_true", help="smoke run: 240x160, few repeats")
    parser.add_argument("--write-results", action="store_true", help="update RESULTS.md")
    args = parser.parse_args(argv)
    if args.quick:
        args.width, args.height, args.repeats, args.numpy_repeats, args.warmup = 240, 160, 3, 1, 1
    w, h = args.width, args.height
    machine = common.machine_line()
    print(machine)

    graph = compile_graph(olympic_rings)
    params = resolve(olympic_rings.params, None, "olympic_rings")  # float64 NumPy arrays
    device_params = {k: jnp.asarray(v, jnp.float32) for k, v in params.items()}
    seed = np.uint32(0)
    dirax_fn = jax_backend.lower(graph, (w, h))
    # proposed backend change: the fields leave the jit as one (C, H, W) array
    stacked_fn = jax.jit(lambda p, i, s: jnp.stack(dirax_fn(p, i, s)[0], axis=0))
    packed_fn = packed_lowering(graph, (w, h))
    channels_fn, rgb_fn = hand_jax_channels(w, h), hand_jax_rgb(w, h)

    def block(out):
        return jax.block_until_ready(out)

    def fields_image(out):
        return np.stack(out[0], axis=-1)

    def channels_image(out):
        return np.stack(out, axis=-1)

    # name -> (call, repeats, image of the result, the dirax row its ratio is taken against)
    cases = {}
    for tag, p in (("", params), (" [device params]", device_params)):
        dirax = "dirax JAX" + tag
        cases[dirax] = (lambda p=p: block(dirax_fn(p, {}, seed)), args.repeats, fields_image)
        cases["hand JAX, per channel" + tag] = (
            lambda p=p: block(channels_fn(p)),
            args.repeats,
            channels_image,
        )
        cases["hand JAX, (H, W, 3)" + tag] = (
            lambda p=p: block(rgb_fn(p)),
            args.repeats,
            np.asarray,
        )
        cases["dirax JAX, fields stacked in jit" + tag] = (
            lambda p=p: block(stacked_fn(p, {}, seed)),
            args.repeats,
            lambda out: np.moveaxis(np.asarray(out), 0, -1),
        )
        cases["dirax IR, channels packed (prototype)" + tag] = (
            lambda p=p: block(packed_fn(p)),
            args.repeats,
            np.asarray,
        )
    cases["hand NumPy f32"] = (lambda: hand_numpy(w, h, params), args.numpy_repeats, np.asarray)
    cases["dirax NumPy reference f32"] = (
        lambda: numpy_ref.evaluate(graph, (w, h), params, dtype=np.float32),
        args.numpy_repeats,
        lambda out: np.stack(out.fields, axis=-1),
    )

    reference = cases["dirax JAX"][2](cases["dirax JAX"][0]())
    bad = []
    for name, (call, _, image) in cases.items():
        diff = float(np.max(np.abs(image(call()) - reference)))
        print(f"check {name}: max |diff| vs dirax JAX = {diff:.3g}")
        if not diff <= args.tol:
            bad.append(name)
    if bad:
        print(f"images disagree beyond {args.tol}: {bad}; not timing", file=sys.stderr)
        return 1

    times = common.interleaved_times(
        [(name, call, n) for name, (call, n, _) in cases.items()], args.warmup
    )
    ms = {name: common.median(t) * 1e3 for name, t in times.items()}
    best = {name: min(t) * 1e3 for name, t in times.items()}

    def peer(name):
        return "dirax JAX [device params]" if name.endswith("[device params]") else "dirax JAX"

    headers = [
        "implementation",
        "ms/frame median",
        "ms/frame min",
        "repeats",
        "dirax JAX throughput ÷ this (median)",
        "(min)",
    ]
    rows = [
        [
            name,
            f"{ms[name]:.2f}",
            f"{best[name]:.2f}",
            len(times[name]),
            f"{ms[name] / ms[peer(name)]:.2f}",
            f"{best[name] / best[peer(name)]:.2f}",
        ]
        for name in cases
    ]
    print()
    print(common.text_table(headers, rows))

    hlo_cases = [
        ("dirax JAX", dirax_fn, (params, {}, seed)),
        ("hand JAX, per channel", channels_fn, (params,)),
        ("hand JAX, (H, W, 3)", rgb_fn, (params,)),
        ("dirax JAX, fields stacked in jit", stacked_fn, (params, {}, seed)),
        ("dirax IR, channels packed (prototype)", packed_fn, (params,)),
    ]
    hlo_headers = ["compiled variant", "fusions", "compare ops", "outputs"]
    hlo_rows = [[name, *hlo_stats(fn, *a)] for name, fn, a in hlo_cases]
    print()
    print(common.text_table(hlo_headers, hlo_rows))

    base = ms["dirax JAX"]
    vs_channels = ms["hand JAX, per channel"] / base
    vs_rgb = ms["hand JAX, (H, W, 3)"] / base
    vs_numpy = ms["hand NumPy f32"] / base
    stacked = ms["hand JAX, (H, W, 3)"] / ms["dirax JAX, fields stacked in jit"]
    packed = ms["hand JAX, (H, W, 3)"] / ms["dirax IR, channels packed (prototype)"]

    def verdict(r):
        return "meets" if r >= GOAL else "misses"

    summary = (
        f"dirax JAX / hand JAX (per channel) = {vs_channels:.3f} ({verdict(vs_channels)} the "
        f"{GOAL} goal); dirax JAX / hand JAX (H, W, 3) = {vs_rgb:.3f} ({verdict(vs_rgb)} it); "
        f"dirax JAX / hand NumPy = {vs_numpy:.1f}x. Against hand JAX (H, W, 3), the fields "
        f"stacked inside the jit reach {stacked:.2f} and the channel-packed prototype "
        f"{packed:.2f}. (Throughput ratios of medians; params as the NumPy dict from resolve.)"
    )
    print()
    print(summary)

    if args.write_results:
        command = "python benchmarks/render_throughput.py" + (" --quick" if args.quick else "")
        body = "\n\n".join(
            [
                f"`{command}` — {w}x{h}, {args.repeats} JAX / {args.numpy_repeats} NumPy "
                f"repeats after {args.warmup} warm-up calls, round-robin, median.",
                f"Machine: {machine}.",
                common.markdown_table(headers, rows),
                "Compiled HLO (XLA CPU, optimised):",
                common.markdown_table(hlo_headers, hlo_rows),
                f"Result: {summary}",
            ]
        )
        common.update_section("render_throughput", body)
    return 0


if __name__ == "__main__":
    sys.exit(main())
