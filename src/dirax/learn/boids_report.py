"""curves.png of `dirax learn boids`: the single-step error of each model against m.

Sits at the end of `dirax.learn` beside `report` (whose summary.json writer the boids run
uses); written through `dirax.optimize.rundir` (atomic).
"""

from __future__ import annotations

from pathlib import Path

from dirax.learn.report import write_figure

STYLE = {"ours": ("tab:blue", "ours (trace)"), "io": ("tab:red", "I/O"), "naive": ("gray", "naive")}


def write_boids_curves(folder: Path, errors: dict, train_range: tuple[int, int]) -> Path:
    """Error (log scale) against the step size m, the training range shaded (Fig. 6.8b)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = sorted(int(m) for m in errors)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.axvspan(*train_range, color="0.9", label="training range")
    for name, (colour, label) in STYLE.items():
        ax.plot(steps, [errors[str(m)][name] for m in steps], "o-", color=colour, label=label)
    ax.set_yscale("log")
    ax.set_xlabel("step size m (fine steps)")
    ax.set_ylabel("single-step error (normalised MSE)")
    ax.legend()
    ax.grid(alpha=0.3)
    return write_figure(fig, folder / "curves.png")
