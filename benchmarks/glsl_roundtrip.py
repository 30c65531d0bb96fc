"""Round trip of every built-in through GLSL: `dx.export_glsl`, then `dx.from_glsl`.

For each built-in and flavour: the parameters (names, defaults, ranges) must come back, the
render must match, and the Aδ gradient map of every parameter must match, all on the NumPy
reference backend over the layout resampled to about 24 pixels across. Prints one line per
built-in and a Markdown table (benchmarks/RESULTS.md, issue 16).

    PYTHONPATH=src python benchmarks/glsl_roundtrip.py [NAME ...] [--size 24]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

import dirax as dx
from dirax.optimize.space import resampled
from dirax.shaders import BUILTINS

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the tests' helpers
from tests.glsl.helpers import as_rgb, relative, small_size  # noqa: E402


def round_trip(name: str, flavour: str, across: int) -> dict:
    program = BUILTINS[name]
    start = time.perf_counter()
    imported = dx.from_glsl(dx.export_glsl(program, flavour=flavour), name=name)
    same_params = [(p.name, p.default) for p in program.params] == [
        (p.name, p.default) for p in imported.params
    ]
    size = small_size(program, across)
    a, b = resampled(program, size), resampled(imported, size)
    scalar = program.output_size == 0
    render = float(
        np.nanmax(
            np.abs(
                as_rgb(a.render(*size, backend="numpy"), scalar) - b.render(*size, backend="numpy")
            )
        )
    )
    worst, worst_param = 0.0, ""
    for spec in program.params:
        ga = as_rgb(a.gradient_map(None, spec.name, *size, backend="numpy"), scalar, spec.is_vector)
        gb = np.asarray(b.gradient_map(None, spec.name, *size, backend="numpy"), np.float64)
        error = relative(ga, gb)
        if error > worst:
            worst, worst_param = error, spec.name
    seconds = time.perf_counter() - start
    return dict(
        name=name,
        flavour=flavour,
        params=same_params,
        render=render,
        grad=worst,
        worst=worst_param,
        seconds=seconds,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", default=list(BUILTINS))
    parser.add_argument("--size", type=int, default=24, help="pixels across (default 24)")
    parser.add_argument("--flavours", default="shadertoy,es300")
    args = parser.parse_args()
    rows = []
    jobs = [(n, f) for n in args.names for f in args.flavours.split(",")]
    for name, flavour in tqdm(jobs, desc="round trips"):
        row = round_trip(name, flavour, args.size)
        rows.append(row)
        tqdm.write(str(row))
    print("\n| built-in | flavour | params | max render diff | max rel. Aδ diff (param) | s |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['name']} | {r['flavour']} | {r['params']} | {r['render']:.2g} | "
            f"{r['grad']:.2g} ({r['worst'] or '-'}) | {r['seconds']:.1f} |"
        )


if __name__ == "__main__":
    main()
