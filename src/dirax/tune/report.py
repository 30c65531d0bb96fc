"""The files a tuning run leaves in its out folder (spec §5.4-5.5, Figs. 5.1 and 5.6).

Part of `dirax.tune`, the last step of `tune_smoothing`:

- `pareto.png`: error vs time, both relative to no AA (log-log): every variant evaluated, our
  front, the Dorn-only front, supersampling n = 2 ... (as far as measured), no AA at (1, 1).
- `front.json`: every non-dominated variant (rule per node, ρ per binary node, error, time),
  the baselines and how the search ran.
- `variant_NN.json`: one variant file per front member, fastest first (`dirax render
  --smooth`).
- `rules.md`: Table 5.3-style shares of the rules on the front, its fastest, median and
  slowest members, and ρ shares.
- `strip.png`: no AA | ours | supersampling at equal time | ground truth, with per-pixel
  error heat maps below. "Ours" is `TuneResult.pick()`: the lowest-error front variant at
  most 10x no-AA time (spec T12's proposed rule); supersampling is the measured n whose time
  is closest to it.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from dirax.optimize import rundir
from dirax.tune import truth as T
from dirax.tune.variants import RULES, save_variant, shares

STRIP_MAX_TIME = 10.0


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _member_json(m, file: str | None) -> dict:
    return {
        "error": m.error,
        "time": m.time,
        "error_abs": m.error_abs,
        "seconds": m.seconds,
        "generation": m.generation,
        "origin": m.origin,
        "file": file,
        "rules": {str(k): v for k, v in m.rules.items()},
        "rho": {str(k): v for k, v in m.rho.items()},
    }


def _search_json(search, config) -> dict | None:
    if search is None:
        return None
    return {
        "generations": search.generations,
        "evaluations": len(search.archive),
        "failures": sum(1 for i in search.archive if not i.score.ok),
        "stopped": search.stopped,
        "seconds": search.seconds,
        "seed": config.seed,
        "population": config.population,
        "rules": list(config.rules),
    }


def write_reports(result, evaluator, out: Path, image_spp: int = T.IMAGE_SPP) -> dict:
    """Write every report of a tuning run under `out`; returns name -> path."""
    rundir.before_write(out)  # a --force claim on `out`: the earlier run goes now
    files: dict[str, Path] = {}
    meta = {"scene": result.scene, "sigma": result.sigma, "size": list(result.size)}
    names = []
    for old in out.glob("variant_*.json"):  # an earlier run's longer front must not linger
        index = old.stem.removeprefix("variant_")
        if index.isdigit() and int(index) >= len(result.front):
            old.unlink()
    for k, m in enumerate(result.front):
        name = f"variant_{k:02d}.json"
        save_variant(out / name, result.space, m.variant, error=m.error, time=m.time, **meta)
        names.append(name)
        files[name] = out / name
    front = {
        "program": result.program.name,
        "fingerprint": result.space.fingerprint,
        **meta,
        "error_metric": "RMS over points and channels, values clamped to [0, 1]",
        "points": len(evaluator.points),
        "timer": result.harness,  # "gl": GLSL shaders on headless GL; "jax": XLA on the CPU
        "no_aa": result.no_aa,
        "supersampling": result.supersampling,
        "search": _search_json(result.search, result.config),
        "dorn_search": _search_json(result.dorn_search, result.config),
        "front": [_member_json(m, n) for m, n in zip(result.front, names, strict=True)],
        "dorn_front": [_member_json(m, None) for m in result.dorn_front],
        # every variant evaluated, in order: (error, time) and its rule shares, for analysis
        "archive": [
            {
                "error": i.score.error,
                "time": i.score.time,
                "generation": i.generation,
                "origin": i.origin,
                "failure": i.score.failure,
                "shares": shares(result.space, i.variant),
            }
            for i in result.archive
        ],
    }
    rundir.write_text(out / "front.json", json.dumps(front, indent=1) + "\n")
    files["front.json"] = out / "front.json"
    files["rules.md"] = write_rules(result, out / "rules.md")
    files["pareto.png"] = plot_pareto(result, out / "pareto.png")
    files["strip.png"] = plot_strip(result, evaluator, out / "strip.png", image_spp)
    return files


# --- Table 5.3 ------------------------------------------------------------------------------------


def _row(label: str, values: dict[str, float]) -> str:
    return f"| {label} | " + " | ".join(f"{100 * values[r]:.0f}%" for r in RULES) + " |"


def rule_table(result) -> dict[str, dict[str, float]]:
    """Shares of each rule family over the front (mean over members) and for its fastest,
    median and slowest members (node fractions of the expression nodes)."""
    front = result.front
    if not front:
        return {}
    per = [shares(result.space, m.variant) for m in front]
    mean = {r: float(np.mean([p[r] for p in per])) for r in RULES}
    by_time = sorted(range(len(front)), key=lambda i: front[i].time)
    return {
        "Pareto frontier": mean,
        "fastest time": per[by_time[0]],
        "median time": per[by_time[len(by_time) // 2]],
        "slowest time": per[by_time[-1]],
    }


def rho_shares(result) -> dict[str, float]:
    """ρ modes over the gaussian binary nodes of the front, and the fraction of front
    variants whose gaussian binary nodes mostly use ρ = 0."""
    counts = {"zero": 0, "constant": 0, "affine": 0}
    prefer_zero, with_binary = 0, 0
    for m in result.front:
        modes = [
            g.rho
            for g, b in zip(m.variant, result.space.binary, strict=True)
            if b and g.rule == "gaussian"
        ]
        for r in modes:
            counts[r] += 1
        if modes:
            with_binary += 1
            prefer_zero += modes.count("zero") * 2 > len(modes)
    total = sum(counts.values())
    out = {k: (v / total if total else 0.0) for k, v in counts.items()}
    out["variants preferring zero"] = prefer_zero / with_binary if with_binary else 0.0
    return out


def write_rules(result, path: Path) -> Path:
    table = rule_table(result)
    lines = [
        f"# Rules chosen for {result.program.name}",
        "",
        f"{len(result.space)} expression nodes; {len(result.front)} variants on the front "
        f"({len(result.archive)} evaluated). Shares are fractions of expression nodes "
        "(Table 5.3 style; 'Pareto frontier' is the mean over the front's members).",
        "",
        "| | " + " | ".join(RULES) + " |",
        "|---" * (len(RULES) + 1) + "|",
    ]
    lines += [_row(label, values) for label, values in table.items()]
    rho = rho_shares(result)
    lines += [
        "",
        "rho modes on the front's gaussian binary nodes: "
        + ", ".join(f"{k} {100 * rho[k]:.0f}%" for k in ("zero", "constant", "affine"))
        + f"; front variants preferring rho = 0: {100 * rho['variants preferring zero']:.0f}%",
        "",
        "| # | error (rel. no AA) | time (rel. no AA) | rules (none/dorn/gaussian/mc) |",
        "|---|---|---|---|",
    ]
    for k, m in enumerate(result.front):
        s = shares(result.space, m.variant)
        mix = "/".join(f"{100 * s[r]:.0f}" for r in ("none", "dorn", "gaussian", "mc"))
        lines.append(f"| {k:02d} | {m.error:.3f} | {m.time:.2f} | {mix} |")
    rundir.write_text(path, "\n".join(lines) + "\n")
    return path


# --- figures --------------------------------------------------------------------------------------


def _steps(members):
    pts = sorted((m.time, m.error) for m in members)
    return [p[0] for p in pts], [p[1] for p in pts]


def plot_pareto(result, path: Path) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.6), dpi=110)
    ok = [i for i in result.archive if i.score.ok]
    ax.scatter(
        [i.score.time for i in ok],
        [i.score.error for i in ok],
        s=8,
        color="0.8",
        label="variants evaluated",
        zorder=1,
    )
    if result.dorn_front and result.dorn_search is not None:
        x, y = _steps(result.dorn_front)
        ax.step(x, y, where="post", color="tab:orange", marker="s", ms=4, label="Dorn-only front")
    if result.supersampling:
        ss = result.supersampling
        ax.plot(
            [s["time"] for s in ss],
            [s["error"] for s in ss],
            "^-",
            color="tab:green",
            ms=4,
            label="supersampling",
        )
        for s in ss:
            ax.annotate(
                str(s["n"]),
                (s["time"], s["error"]),
                fontsize=7,
                color="tab:green",
                xytext=(3, 3),
                textcoords="offset points",
            )
    x, y = _steps(result.front)
    ax.step(x, y, where="post", color="tab:blue", marker="o", ms=4, label="ours (front)", zorder=3)
    ax.scatter([1.0], [1.0], marker="*", s=120, color="k", label="no AA", zorder=4)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("time relative to no AA")
    ax.set_ylabel("L2 error relative to no AA")
    ax.set_title(f"{result.program.name}: error vs time ({len(ok)} variants)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def equal_time_samples(result, time: float) -> dict | None:
    """The measured supersampling entry whose time is closest to `time` (log scale)."""
    if not result.supersampling:
        return None
    return min(result.supersampling, key=lambda s: abs(np.log(s["time"] / time)))


def plot_strip(result, evaluator, path: Path, image_spp: int) -> Path:
    plt = _plt()
    truth = evaluator.truth_image(image_spp)
    ours = result.pick(STRIP_MAX_TIME) if result.front else None
    ss = equal_time_samples(result, ours.time if ours else 1.0)
    # (title, image, error, seconds); the ground truth has neither
    panels: list[tuple[str, np.ndarray, float | None, float | None]] = [
        ("no AA", evaluator.image(None), 1.0, 1.0)
    ]
    if ours is not None:
        panels.append(("ours", evaluator.image(ours.variant), ours.error, ours.time))
    if ss is not None:
        image = evaluator.supersampled_image(ss["n"])
        panels.append((f"supersampling n={ss['n']}", image, ss["error"], ss["time"]))
    panels.append((f"ground truth ({image_spp} spp)", truth, None, None))
    maps = [T.pixel_error_map(img, truth) for _, img, _, _ in panels[:-1]]
    top = max(float(np.percentile(m, 99.5)) for m in maps) or 1.0
    n = len(panels)
    w, h = result.size
    fig, axes = plt.subplots(2, n, figsize=(3.2 * n, 2 * 3.2 * h / w + 0.9), dpi=110, squeeze=False)
    for k, (title, img, err, tim) in enumerate(panels):
        ax = axes[0][k]
        ax.imshow(T.clamp(img), cmap="gray" if img.ndim == 2 else None, vmin=0, vmax=1)
        if err is not None:
            title = f"{title}\nerror {err:.2f}x, time {tim:.1f}x"
        ax.set_title(title, fontsize=8)
        heat = axes[1][k]
        if k < len(maps):
            heat.imshow(maps[k], cmap="inferno", vmin=0, vmax=top)
            heat.set_title("per-pixel L2 error", fontsize=7)
        for a in (ax, heat):
            a.set_xticks([])
            a.set_yticks([])
    axes[1][-1].axis("off")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
