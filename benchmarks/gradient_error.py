"""The §2.9 gradient error of Aδ next to its peers, measured in one run per shader.

For each shader, one parameter segment theta_0 -> theta_1 (a random unit direction in
normalised units theta / range, half-length --half-length) and one RHS estimate (the change
of the prefiltered image along it) are shared by every method, which each integrate their
own gradient along the segment (dissertation §2.9, spec ch2-3 §6; `dirax.optimize.metrics`):

  Aδ         dirax "adelta" (prefilters along the axis it picks per pixel)
  dirax AD   dirax "ad": classic reverse mode, zero through every jump
  JAX AD     JAX's own autodiff (jax.jvp) of the lowered program: jumps in jnp.where get nothing
  FD*        central differences per parameter, the best of --steps (1 sample per pixel)
  SPSA*      simultaneous perturbation, 2 Rademacher draws, the best of --steps

Reported per shader: each method's mean error over pixels, the RHS noise floor, the ratios
FD*/Aδ and SPSA*/Aδ (goal: >= 5 on circle, ring and the 10-ring program), seconds per
method (JAX compile included, and shown on its own) and an error heat map per method in
out/benchmarks/gradient_error_<shader>.png (one shared colour scale, so panels compare).

Shaders: `circle`, `ring`, `rectangle` are the built-ins placed inside a 64x64 image at
sub-pixel positions (their declared ranges, hence the normalised units, are the built-ins').
`olympic_rings` is the 80-parameter built-in at its default logo parameters, scaled down by
--scale for the CPU: `fn(x * S, y * S, p)` over a (960/S)x(640/S) grid, same declarations.

    python benchmarks/gradient_error.py --shaders circle ring rectangle   # paper counts
    python benchmarks/gradient_error.py --shaders olympic_rings           # reduced counts
    python benchmarks/gradient_error.py --quick                           # smoke run
    python benchmarks/gradient_error.py --write-results                   # update RESULTS.md
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import common
import jax
import numpy as np

import dirax as dx
from dirax.compile import compile_graph
from dirax.optimize import metrics as M
from dirax.shaders import circle, olympic_rings, rectangle, ring

GOAL_RATIO = 5.0  # FD* / Aδ and SPSA* / Aδ
GOAL_SHADERS = ("circle", "ring", "olympic_rings")
METHOD_LABELS = {
    "adelta": "Aδ",
    "ad": "dirax AD",
    "jax": "JAX AD (jax.jvp)",
    "fd": "FD*",
    "spsa": "SPSA*",
}


@dataclass
class Case:
    """One shader: its program, where it sits, and the sample counts it is measured with."""

    program: dx.Program
    params: dict | None
    size: tuple[int, int]
    half_length: float
    rhs: int
    lhs: int
    steps: tuple[float, ...]
    batch: int = 64
    note: str = ""
    extra: dict = field(default_factory=dict)


def scaled_rings(scale: int) -> dx.Program:
    """olympic_rings drawn over a grid `scale` times coarser: same 80 declarations."""
    decl = {}
    for s in olympic_rings.params:
        pick = (lambda t: t) if s.is_vector else (lambda t: t[0])
        decl[s.name] = dx.param(pick(s.default), lo=pick(s.lo), hi=pick(s.hi))
    fn = olympic_rings.fn
    return dx.program(params=decl, name=f"olympic_rings_x{scale}")(
        lambda x, y, p: fn(x * scale, y * scale, p)
    )


def cases(args) -> dict[str, Case]:
    steps = tuple(args.steps)
    small = dict(rhs=args.rhs or 10**5, lhs=args.lhs or 10**4, steps=steps, half_length=1e-3)
    scale = args.scale
    return {
        "circle": Case(
            circle, {"cx": 32.4, "cy": 31.7, "r": 20.3}, (64, 64), note="colour at default", **small
        ),
        "ring": Case(
            ring,
            {"cx": 31.6, "cy": 32.3, "r": 20.7, "stroke": 6.4},
            (64, 64),
            note="colour at default",
            **small,
        ),
        "rectangle": Case(
            rectangle,
            {"cx": 32.3, "cy": 46.6, "width": 30.5, "height": 28.2, "angle": 0.3},
            (64, 64),
            note="colour at default",
            **small,
        ),
        "olympic_rings": Case(
            scaled_rings(scale),
            None,
            (960 // scale, 640 // scale),
            half_length=2e-3,
            rhs=args.rhs or 10**5,
            lhs=args.lhs or 800,
            steps=tuple(args.ring_steps),
            batch=16,
            note=f"olympic_rings defaults (the five-ring logo; rings 5-9 off-image), x*{scale}",
            extra={"scale": scale},
        ),
    }


class CompileClock:
    """Seconds JAX spends tracing, lowering and XLA-compiling, from jax.monitoring events."""

    EVENTS = (
        "/jax/core/compile/jaxpr_trace_duration",
        "/jax/core/compile/jaxpr_to_mlir_module_duration",
        "/jax/core/compile/backend_compile_duration",
    )

    def __init__(self):
        self.total = 0.0
        jax.monitoring.register_event_duration_secs_listener(self._listen)

    def _listen(self, event, duration, **_):
        if event in self.EVENTS:
            self.total += duration


def measure(name: str, case: Case, methods, seed: int, progress: bool, clock: CompileClock):
    """Every method's error on one shared segment and RHS, with wall and compile seconds."""
    prog = case.program
    dims = prog.grid_dims(*case.size)
    seg = M.Segment(prog, case.params, dims, case.half_length, None, seed, case.batch)
    timings = {}

    def timed(label, fn):
        c0, t0 = clock.total, time.perf_counter()
        out = fn()
        timings[label] = (time.perf_counter() - t0, clock.total - c0)
        wall, comp = timings[label]
        print(f"  {label}: {wall:.1f} s (compile {comp:.1f} s)", flush=True)
        return out

    rhs, noise = timed("rhs", lambda: M.estimate_rhs(seg, case.rhs, seed, progress))
    results = {}
    for method in methods:
        if method in ("adelta", "ad", "jax"):
            fn = {"adelta": M.lhs_adelta, "ad": M.lhs_ad, "jax": M.lhs_jax}[method]
            lhs = timed(method, lambda fn=fn: fn(seg, case.lhs, seed, progress))
            results[method] = {"lhs": lhs, "step": None, "per_step": {}}
            continue
        tried = {}

        def run_steps(method=method, tried=tried):
            for h in case.steps:
                if method == "fd":
                    tried[h] = M.lhs_fd(seg, case.lhs, seed, progress, h)
                else:
                    tried[h] = M.lhs_spsa(seg, case.lhs, seed, progress, h, 2)

        timed(method, run_steps)
        per_step = {h: float(np.abs(rhs - lhs).mean()) for h, lhs in tried.items()}
        best = min(per_step, key=per_step.get)
        results[method] = {"lhs": tried[best], "step": best, "per_step": per_step}
    for r in results.values():
        r["error_map"] = np.abs(rhs - r["lhs"])
        r["mean"] = float(r["error_map"].mean())
    info = {
        "shader": name,
        "program": prog.name,
        "size": list(case.size),
        "params": n_params(prog),
        "dirac": len(prog.info()["dirac_params"]),
        "nodes": {
            "forward": len(prog.graph.nodes),
            "adelta": len(compile_graph(prog, "adelta").nodes),
        },
        "half_length": case.half_length,
        "rhs_samples": case.rhs,
        "lhs_samples": case.lhs,
        "steps": list(case.steps),
        "seed": seed,
        "noise_floor": noise,
        "mean_abs_rhs": float(np.abs(rhs).mean()),
        "sum_rhs": float(rhs.sum()),
        "sum_abs_rhs": float(np.abs(rhs).sum()),
        "seconds": {k: v[0] for k, v in timings.items()},
        "compile_seconds": {k: v[1] for k, v in timings.items()},
        "methods": {
            m: {
                "mean": r["mean"],
                "step": r["step"],
                "per_step": {f"{h:g}": e for h, e in r["per_step"].items()},
                "sum_lhs": float(r["lhs"].sum()),
            }
            for m, r in results.items()
        },
    }
    return info, rhs, results


def source_state() -> str:
    """The commit a run used, and whether src/ had uncommitted changes (others edit it)."""
    root = Path(__file__).resolve().parent.parent

    def git(*a):
        return subprocess.run(["git", *a], cwd=root, capture_output=True, text=True).stdout

    try:
        head = git("rev-parse", "--short", "HEAD").strip() or "unknown"
        dirty = git("status", "--porcelain", "src").strip()
    except OSError:
        return "unknown commit"
    return f"commit {head}" + (" + uncommitted changes in src/" if dirty else "")


def n_params(prog) -> int:
    return sum(s.size for s in prog.params)


def heat_map(path: Path, name: str, info: dict, rhs: np.ndarray, results: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    methods = list(results)
    h, w = rhs.shape
    fig, axes = plt.subplots(
        1, len(methods) + 1, figsize=(2.6 * (len(methods) + 1), 2.6 * h / w + 0.9), squeeze=False
    )
    axes = axes[0]
    lim = float(np.abs(rhs).max()) or 1.0
    im = axes[0].imshow(rhs, cmap="RdBu_r", vmin=-lim, vmax=lim, interpolation="nearest")
    axes[0].set_title(f"RHS (signed)\nmean|RHS| {info['mean_abs_rhs']:.2e}", fontsize=8)
    fig.colorbar(im, ax=axes[0], fraction=0.046, pad=0.02)
    # one shared scale for every error panel: the 99.5th percentile of the worst of Aδ, FD*
    # and SPSA* (the AD panels, an order of magnitude worse, saturate)
    scaled = [m for m in methods if m not in ("ad", "jax")] or methods
    vmax = max(float(np.quantile(results[m]["error_map"], 0.995)) for m in scaled) or 1.0
    for ax, m in zip(axes[1:], methods, strict=True):
        r = results[m]
        im = ax.imshow(r["error_map"], cmap="magma", vmin=0.0, vmax=vmax, interpolation="nearest")
        step = f", h={r['step']:g}" if r["step"] is not None else ""
        ax.set_title(f"{METHOD_LABELS[m]}{step}\nmean error {r['mean']:.2e}", fontsize=8)
    fig.colorbar(im, ax=axes[-1], fraction=0.046, pad=0.02)
    for ax in axes:
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle(
        f"{name} {info['size'][0]}x{info['size'][1]}: |RHS - LHS| per pixel\n"
        f"(noise floor {info['noise_floor']:.2e}; one colour scale, AD panels saturate)",
        fontsize=9,
    )
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def table(info: dict) -> tuple[list[str], list[list[str]]]:
    ours = info["methods"].get("adelta", {}).get("mean")
    headers = [
        "method",
        "mean error",
        "÷ Aδ",
        "÷ noise floor",
        "best step",
        "error per step",
        "Σ LHS (Σ RHS " + f"{info['sum_rhs']:.3f})",
        "seconds",
        "of which JAX compile",
    ]
    rows = []
    for m, r in info["methods"].items():
        per = ", ".join(f"{h}: {e:.2e}" for h, e in r["per_step"].items()) or ""
        rows.append(
            [
                METHOD_LABELS[m],
                f"{r['mean']:.3e}",
                f"{r['mean'] / ours:.2f}" if ours else "",
                f"{r['mean'] / info['noise_floor']:.1f}",
                f"{r['step']:g}" if r["step"] is not None else "",
                per,
                f"{r['sum_lhs']:.3f}",
                f"{info['seconds'][m]:.1f}",
                f"{info['compile_seconds'][m]:.1f}",
            ]
        )
    rows.append(
        [
            "RHS (2 halves)",
            f"noise floor {info['noise_floor']:.3e}",
            "",
            "1.0",
            "",
            f"mean abs RHS {info['mean_abs_rhs']:.3e}",
            "",
            f"{info['seconds']['rhs']:.1f}",
            f"{info['compile_seconds']['rhs']:.1f}",
        ]
    )
    return headers, rows


def verdict(info: dict) -> str:
    ms = info["methods"]
    if "adelta" not in ms:
        return "Aδ not measured."
    ours = ms["adelta"]["mean"]
    parts = []
    for m in ("fd", "spsa"):
        if m in ms:
            ratio = ms[m]["mean"] / ours
            if info["shader"] in GOAL_SHADERS:
                met = "meets" if ratio >= GOAL_RATIO else "misses"
                goal = f"{met} the {GOAL_RATIO:g}x goal"
                parts.append(f"{METHOD_LABELS[m]}/Aδ = {ratio:.2f} ({goal})")
            else:
                parts.append(f"{METHOD_LABELS[m]}/Aδ = {ratio:.2f} (no goal set)")
    floor = ours / info["noise_floor"]
    parts.append(f"Aδ is {floor:.1f}x the RHS noise floor")
    for m in ("ad", "jax"):
        if m in ms:
            parts.append(f"{METHOD_LABELS[m]}/Aδ = {ms[m]['mean'] / ours:.1f}")
    return "; ".join(parts) + "."


def section_body(info: dict, command: str, machine: str, png: str) -> str:
    headers, rows = table(info)
    size = "x".join(map(str, info["size"]))
    counts = (
        f"RHS {info['rhs_samples']:,} samples (two halves, common random numbers), "
        f"LHS {info['lhs_samples']:,} quadrature points x 1 kernel sample, "
        f"steps {', '.join(f'{h:g}' for h in info['steps'])} (normalised), SPSA 2 draws, "
        f"half-length {info['half_length']:g} (normalised), seed {info['seed']}"
    )
    return "\n\n".join(
        [
            f"`{command}` — {info['program']} at {size}, {info['params']} parameter components "
            f"({info['dirac']} Dirac parameter names), params {info['params_text']}; {counts}. "
            f"Total {info['total_seconds']:.0f} s.",
            f"Machine: {machine}. Source: {info['source']}; graphs: forward "
            f"{info['nodes']['forward']} nodes, Aδ {info['nodes']['adelta']} nodes.",
            common.markdown_table(headers, rows),
            f"Result: {verdict(info)} Heat map: `{png}`.",
        ]
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--shaders",
        nargs="+",
        default=None,
        choices=["circle", "ring", "rectangle", "olympic_rings"],
        help="default: all four (--quick: the three small ones)",
    )
    parser.add_argument("--methods", nargs="+", default=list(M.METRIC_METHODS))
    parser.add_argument("--rhs", type=int, help="RHS samples (default 1e5)")
    parser.add_argument("--lhs", type=int, help="LHS points (default 1e4; rings 800)")
    parser.add_argument("--steps", type=float, nargs="+", default=list(M.STEPS))
    parser.add_argument(
        "--ring-steps",
        type=float,
        nargs="+",
        default=[1e-1, 1e-2, 1e-3],
        help="FD/SPSA steps, rings",
    )
    parser.add_argument("--scale", type=int, default=8, help="olympic_rings grid scale S")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--quick", action="store_true", help="smoke run: small counts")
    parser.add_argument("--progress", action="store_true", help="tqdm bars")
    parser.add_argument("--out", default="out/benchmarks", help="folder for PNG and JSON")
    parser.add_argument("--write-results", action="store_true", help="update RESULTS.md")
    args = parser.parse_args(argv)
    if args.quick:
        args.rhs = args.rhs or 4_000
        args.lhs = args.lhs or 200
        args.steps = [1e-2, 1e-3]
        args.shaders = args.shaders or ["circle", "ring", "rectangle"]
    shaders = args.shaders or ["circle", "ring", "rectangle", "olympic_rings"]
    machine = common.machine_line()
    print(machine)
    source = source_state()  # at the start: others may edit src/ while this runs
    clock = CompileClock()
    all_cases = cases(args)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    summary = []
    for name in shaders:
        case = all_cases[name]
        counts = f"rhs {case.rhs}, lhs {case.lhs}, steps {case.steps}"
        print(f"{name}: {case.size}, {counts}", flush=True)
        start = time.perf_counter()
        info, rhs, results = measure(name, case, args.methods, args.seed, args.progress, clock)
        info["total_seconds"] = time.perf_counter() - start
        info["source"] = source
        info["params_text"] = (
            ", ".join(f"{k}={v:g}" for k, v in case.params.items()) + f" ({case.note})"
            if case.params
            else case.note
        )
        # runs at counts other than the defaults get their own files and RESULTS.md section
        tag = name
        if name == "olympic_rings" and args.scale != 8:
            tag += f"_x{args.scale}"
        if (args.rhs or args.lhs) and not args.quick:
            tag += f"_rhs{case.rhs}_lhs{case.lhs}"
        png = out / f"gradient_error_{tag}.png"
        heat_map(png, name, info, rhs, results)
        (out / f"gradient_error_{tag}.json").write_text(json.dumps(info, indent=1))
        lhs_maps = {m: r["lhs"] for m, r in results.items()}
        np.savez_compressed(out / f"gradient_error_{tag}.npz", rhs=rhs, **lhs_maps)
        headers, rows = table(info)
        print(common.text_table(headers, rows))
        print(f"Result: {verdict(info)}  [{png}]  total {info['total_seconds']:.0f} s\n")
        summary.append(info)
        if args.write_results:
            command = f"python benchmarks/gradient_error.py --shaders {name}"
            if args.quick:
                command += " --quick"
            for flag in ("rhs", "lhs"):
                if getattr(args, flag) and not args.quick:
                    command += f" --{flag} {getattr(args, flag)}"
            if name == "olympic_rings" and args.scale != 8:
                command += f" --scale {args.scale}"
            default_steps = (1e-1, 1e-2, 1e-3) if name == "olympic_rings" else M.STEPS
            if not args.quick and tuple(case.steps) != tuple(default_steps):
                flag = "--ring-steps" if name == "olympic_rings" else "--steps"
                command += f" {flag} " + " ".join(f"{h:g}" for h in case.steps)
            if args.seed:
                command += f" --seed {args.seed}"
            common.update_section(
                f"gradient_error_{tag}", section_body(info, command, machine, str(png))
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
