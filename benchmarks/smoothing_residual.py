"""Where a tuned variant's error comes from (issue 19, point 3): per node, the error its rule
introduces, and what its smoothed shader spends per pixel.

Reads the picks `smoothing_gl.py` saved (`OUT/SCENE/pick.json`). For each scene, every
expression node becomes an output of one graph; that graph is smoothed with the pick's rules
(so each node's smoothed mean comes out) and evaluated at random (x, y, t) points on the
NumPy reference, and its true mean there is the average of the plain graph over Gaussian-
jittered samples (σ = 0.5 px). Per node:

    err(k) = median over points of |smoothed mean - true mean| / (spread of the true mean)
    introduced(k) = err(k) - max(err of its expression-node sources)

so the largest `introduced` names the approximation where the error enters (later nodes
inherit it). The pick's smoothed graph is also counted: nodes, and erf / exp / sin+cos
evaluations per pixel (where the time goes).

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
from dirax.transforms.smooth import SmoothOptions, smooth_transform
from dirax.tune import truth as T
from dirax.tune.variants import Space, load_variant

SECTION = "smoothing_residual"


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
    smoothed = smooth_transform(multi, SmoothOptions(sigma=0.5, rule="none", rules=rules))
    got = evaluate(smoothed, points, params, time_param)
    want = true_means(as_floats(multi), points, params, time_param, samples)
    # a node that is (nearly) constant over the points is measured against 1 % of its size
    scale = np.sqrt(np.mean(want**2, axis=1))
    spread = np.maximum(np.maximum(want.std(axis=1), 0.01 * scale), 1e-3)
    # the median over points: intermediate values of the sky (no plane hit) or near the
    # horizon are heavy-tailed and never reach the picture; they must not decide the ranking
    err = np.median(np.abs(got - want), axis=1) / spread
    position = {n.id: k for k, n in enumerate(nodes)}
    introduced = []
    for k, n in enumerate(nodes):
        inherited = max((err[position[s.id]] for s in n.src if s.id in position), default=0.0)
        introduced.append((err[k] - inherited, n.op.name.lower(), variant[k].name, k))
    introduced.sort(reverse=True)
    by_op = Counter()
    for value, op, _, _ in introduced:
        by_op[op] += max(value, 0.0)
    pick_graph = smooth_transform(graph, SmoothOptions(sigma=0.5, rule="none", rules=rules))
    ops = Counter(n.op for n in pick_graph.nodes)
    return {
        "scene": program.name,
        "pick_error": data.get("error"),
        "pick_time": data.get("time"),
        "top": introduced[:3],
        "by_op": by_op.most_common(3),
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
            "top nodes: introduced err (op, rule, position)",
            "introduced err by op",
            "smoothed nodes (plain)",
            "erf / exp / sin+cos per pixel",
        ],
        [
            [
                r["scene"],
                f"{r['pick_error']:.3g}, {r['pick_time']:.3g}x",
                "; ".join(f"{v:.2f} ({op}, {rule}, #{k})" for v, op, rule, k in r["top"]),
                ", ".join(f"{op} {v:.2f}" for op, v in r["by_op"]),
                f"{r['nodes']} ({r['plain_nodes']})",
                f"{r['erf']} / {r['exp']} / {r['trig']}",
            ]
            for r in rows
        ],
    )
    return (
        f"Machine: {common.machine_line()}. Command: `python benchmarks/smoothing_residual.py "
        f"{' '.join(args.argv)}`. {args.points} random points, true node means from "
        f"{args.samples} jittered samples each; errors of a node's mean relative to its "
        "spread over the points (median over the points).\n\n" + table + "\n"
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
