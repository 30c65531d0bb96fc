"""Where a tuned variant's error comes from (issue 19, point 3): the nodes where it enters,
and what its smoothed shader spends per pixel.

Reads the picks `smoothing_gl.py` saved (`OUT/SCENE/pick.json`). For each scene, every
expression node becomes an output of one graph; that graph is smoothed with the pick's rules
(so each node's smoothed mean comes out) and evaluated at random (x, y, t) points on the
NumPy reference, and its true mean there is the average of the plain graph over Gaussian-
jittered samples (σ = 0.5 px). At the worst 20 % of the points (by the picture's error), a
node whose smoothed mean is off by more than OFF x its spread over the points (at least 5 %
of its size) while none of its expression-node sources is off is an *origin* of the error
there; the origins share that point's squared error. The largest shares name the
approximations where the error enters (later nodes inherit it). The pick's smoothed graph is
also counted: nodes, and erf / exp / sin+cos evaluations per pixel (where the time goes).

    python benchmarks/smoothing_residual.py --out out/bench_smoothing_gl --write
"""

from __future__ import annotations

import argparse
import sys
import warnings
from collections import Counter
from pathlib import Path

import common
import numpy as np

from dirax import scenes
from dirax.backends import numpy_ref
from dirax.compile import compile_graph
from dirax.dsl.params import resolve
from dirax.ir.graph import Graph, copy_into
from dirax.ir.node import GraphBuilder
from dirax.ir.ops import DType, Op
from dirax.smoothing import constant_rho
from dirax.transforms.smooth import SmoothOptions, smooth_transform
from dirax.tune import truth as T
from dirax.tune.variants import Space, load_variant

SECTION = "smoothing_residual"
OFF = 0.1  # a node's mean is "off" at a point beyond this fraction of its spread


def node_graph(graph: Graph, nodes) -> Graph:
    """`graph` with the given nodes as its outputs."""
    names = tuple(f"n{n.id}" for n in nodes)
    return Graph(
        f"{graph.name}.nodes",
        tuple(nodes),
        graph.axes,
        graph.params,
        names,
        inputs=graph.inputs,
        record=graph.record,
    )


def as_floats(graph: Graph) -> Graph:
    """The same outputs, bools as 1.0 / 0.0 (graph outputs must be float)."""
    b = GraphBuilder()
    new = copy_into(b, graph)
    outputs = tuple(
        b.node(Op.SELECT, new[o.id], b.const(1.0), b.const(0.0))
        if o.dtype is DType.BOOL
        else new[o.id]
        for o in graph.outputs
    )
    return Graph(
        graph.name,
        outputs,
        graph.axes,
        graph.params,
        graph.output_names,
        inputs=graph.inputs,
        record=graph.record,
    )


def evaluate(graph: Graph, points: T.Points, params, time_param) -> np.ndarray:
    n = len(points)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fields = numpy_ref.evaluate(
            T.point_graph(graph, time_param),
            (n, 1),
            params,
            points.inputs(n, time_param),
            seed=7,
        ).fields
    return np.stack([np.asarray(f, np.float64).reshape(-1)[:n] for f in fields])


def true_means(graph, points, params, time_param, samples: int, chunk: int = 25):
    rng = np.random.default_rng(3)
    total = 0.0
    for start in range(0, samples, chunk):
        k = min(chunk, samples - start)
        batch = points.repeat(k).jittered(rng, 0.5)
        total = total + evaluate(graph, batch, params, time_param).reshape(-1, len(points), k).sum(
            axis=-1
        )
    return total / samples


def origins(graph, nodes, position, got, want, spread):
    """Blame for the picture's error: at each of the worst 20 % of the points (by output
    error), the nodes whose smoothed mean is off by more than OFF x their spread while none
    of their expression-node sources is ("origins") share that point's squared error.
    Returns (position -> share of the blamed squared error, share of the total squared error
    at those points that some origin took)."""
    outs = [position[o.id] for o in graph.outputs if o.id in position]
    out_err = np.abs(T.clamp(got[outs]) - T.clamp(want[outs])).max(axis=0) ** 2
    worst = np.nonzero(out_err >= np.quantile(out_err, 0.8))[0]
    off = np.abs(got - want) > OFF * spread[:, None]
    sources = [[position[s.id] for s in n.src if s.id in position] for n in nodes]
    blame: Counter = Counter()
    taken = 0.0
    for p in worst:
        found = [
            k for k in range(len(nodes)) if off[k, p] and not any(off[s, p] for s in sources[k])
        ]
        for k in found:
            blame[k] += out_err[p] / len(found)
        taken += out_err[p] if found else 0.0
    total = max(sum(blame.values()), 1e-30)
    return {k: v / total for k, v in blame.items()}, taken / max(out_err[worst].sum(), 1e-30)


def analyse(name: str, out: Path, n_points: int, samples: int) -> dict:
    program = scenes.scene(name, "plane", "none")
    graph = compile_graph(program)
    space = Space.of(program)
    variant, data = load_variant(out / program.name / "pick.json", space)
    params = resolve(program.params, None, program.name)
    time_param = T.TIME_PARAM if T.TIME_PARAM in params else None
    points = T.random_points((480, 320), n_points, 5, time_param is not None)
    nodes = space.nodes
    multi = node_graph(graph, nodes)
    rules = space.node_rules(variant)
    table = constant_rho(graph, (480, 320), params)  # read by nodes on the constant-ρ mode
    options = SmoothOptions(sigma=0.5, rule="none", rules=rules, rho_table=table)
    smoothed = smooth_transform(multi, options)
    got = evaluate(smoothed, points, params, time_param)
    want = true_means(as_floats(multi), points, params, time_param, samples)
    # a node that is (nearly) constant over the points is measured against 5 % of its size
    scale = np.sqrt(np.mean(want**2, axis=1))
    spread = np.maximum(np.maximum(want.std(axis=1), 0.05 * scale), 1e-3)
    position = {n.id: k for k, n in enumerate(nodes)}
    blame, share = origins(graph, nodes, position, got, want, spread)
    by_op = Counter()
    for k, value in blame.items():
        by_op[f"{nodes[k].op.name.lower()} ({variant[k].name})"] += value
    top = sorted(blame.items(), key=lambda kv: -kv[1])[:3]
    pick_graph = smooth_transform(graph, options)
    ops = Counter(n.op for n in pick_graph.nodes)
    return {
        "scene": program.name,
        "pick_error": data.get("error"),
        "pick_time": data.get("time"),
        "top": [(v, nodes[k].op.name.lower(), variant[k].name, k) for k, v in top],
        "by_op": by_op.most_common(3),
        "share": share,
        "nodes": len(pick_graph.nodes),
        "plain_nodes": len(graph.nodes),
        "erf": ops[Op.ERF],
        "exp": ops[Op.EXP],
        "trig": ops[Op.SIN] + ops[Op.COS],
    }


def report(rows, args) -> str:
    table = common.markdown_table(
        [
            "scene",
            "pick err, time (GL)",
            "top origins: share of the error (op, rule, position)",
            "share by op (rule)",
            "blamed",
            "smoothed nodes (plain)",
            "erf / exp / sin+cos per pixel",
        ],
        [
            [
                r["scene"],
                f"{r['pick_error']:.3g}, {r['pick_time']:.3g}x",
                "; ".join(f"{v:.0%} ({op}, {rule}, #{k})" for v, op, rule, k in r["top"]),
                ", ".join(f"{op} {v:.0%}" for op, v in r["by_op"]),
                f"{r['share']:.0%}",
                f"{r['nodes']} ({r['plain_nodes']})",
                f"{r['erf']} / {r['exp']} / {r['trig']}",
            ]
            for r in rows
        ],
    )
    return (
        f"Machine: {common.machine_line()}. Command: `python benchmarks/smoothing_residual.py "
        f"{' '.join(args.argv)}`. {args.points} random points, true node means from "
        f"{args.samples} jittered samples each; origins as in the script's docstring (the "
        "worst 20 % of the points)."
        "\n\n" + table + "\n"
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/bench_smoothing_gl")
    parser.add_argument("--shaders", default="checkerboard,bricks,circles,zigzag")
    parser.add_argument("--points", type=int, default=200)
    parser.add_argument("--samples", type=int, default=400)
    parser.add_argument("--write", action="store_true")
    args = parser.parse_args(argv)
    args.argv = sys.argv[1:] if argv is None else argv
    rows = []
    for name in args.shaders.split(","):
        rows.append(analyse(name, Path(args.out), args.points, args.samples))
        print(rows[-1], flush=True)
    text = report(rows, args)
    print(text)
    if args.write:
        common.update_section(SECTION, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
