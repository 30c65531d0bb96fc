"""What a fit writes: params.json, result.png, compare.png, convergence.png, history.csv and
summary.json. The last step of `dirax fit`; every file is written atomically through
`rundir.atomic_write` (a temporary file, fsynced, then a rename; the temporary file removed
when the write fails), so an interrupted write or a full disk never leaves half a file behind,
and a failed write is an OutputError naming the file.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np

from dirax.loader import REMOVED_KEY
from dirax.optimize import rundir
from dirax.optimize.images import to_uint8


def write_json(path, data) -> None:
    rundir.write_text(path, json.dumps(data, indent=2, allow_nan=False) + "\n")


def save_png(path, image: np.ndarray) -> None:
    """An (H, W), (H, W, 3) or (H, W, 4) array in [0, 1] as an 8-bit PNG, atomically."""
    from PIL import Image

    picture = Image.fromarray(to_uint8(image))
    rundir.atomic_write(path, lambda handle: picture.save(handle, format="PNG"))


def params_document(params: dict, removed=()) -> dict:
    """params.json content: parameter values, plus the pruned components if any."""
    doc = dict(params)
    if removed:
        doc[REMOVED_KEY] = sorted(removed)
    return doc


def compare_image(target, initial, result) -> np.ndarray:
    """target | initial | result | |target - result| (x4, clipped), with 4-pixel gutters."""
    diff = np.clip(np.abs(np.asarray(target) - np.asarray(result)) * 4.0, 0.0, 1.0)
    h = target.shape[0]
    gutter = np.ones((h, 4, 3), dtype=np.float32)
    parts = []
    for image in (target, initial, result, diff):
        parts += [np.asarray(image, np.float32), gutter]
    return np.concatenate(parts[:-1], axis=1)


def write_history(path, history: dict) -> None:
    """One row per (iteration, running restart): time, stage, staged loss, full-resolution
    MSE of the clean render and of the noisy one the gradient saw (equal without random
    variables)."""
    handle = io.StringIO(newline="")
    writer = csv.writer(handle)
    writer.writerow(["iteration", "restart", "time_s", "stage", "loss", "mse", "noisy_mse"])
    for row, it in enumerate(history["iteration"]):
        running = history["running"][row]
        for r in np.flatnonzero(running):
            writer.writerow(
                [
                    int(it),
                    int(r),
                    f"{history['time'][row][r]:.6g}",
                    int(history["stage"][row]),
                    f"{history['loss'][row][r]:.6g}",
                    f"{history['mse'][row][r]:.6g}",
                    f"{history['noisy_mse'][row][r]:.6g}",
                ]
            )
    rundir.write_text(path, handle.getvalue())


def plot_convergence(path, runs: dict, threshold=None, title="") -> None:
    """Figure 3.4-style plot: log10(error / L_min) against seconds, one faint line per restart
    and the median in bold, per method; a grey line at the success threshold and a circle at
    each method's median success time. `runs` maps a label to (times, errors, median_success)
    with (iterations, restarts) arrays (nan where a restart no longer ran)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    floor = min(float(np.nanmin(e)) for _, e, _ in runs.values() if np.isfinite(e).any())
    floor = max(floor, 1e-12)
    fig, ax = plt.subplots(figsize=(7, 4.2), dpi=110)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for (label, (times, errors, median_success)), color in zip(runs.items(), colors, strict=False):
        with np.errstate(invalid="ignore", divide="ignore"):
            rel = np.log10(np.maximum(errors, floor) / floor)
        for r in range(rel.shape[1]):
            ax.plot(times[:, r], rel[:, r], color=color, alpha=0.18, lw=0.8)
        with np.errstate(all="ignore"):
            import warnings

            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                med_t = np.nanmedian(times, axis=1)
                med_e = np.nanmedian(rel, axis=1)
        ax.plot(med_t, med_e, color=color, lw=2.2, label=f"{label} (median)")
        if median_success is not None and math.isfinite(median_success):
            k = int(np.nanargmin(np.abs(med_t - median_success)))
            ax.plot([median_success], [med_e[k]], "o", color=color, ms=8, mfc="none", mew=2)
    if threshold is not None:
        ax.axhline(np.log10(threshold / floor), color="grey", lw=1, ls="--", label="success")
    ax.set_xlabel("wall-clock time per restart (s)")
    ax.set_ylabel("log10(L2 / L_min)")
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    try:
        rundir.atomic_write(path, lambda handle: fig.savefig(handle, format="png"))
    finally:
        plt.close(fig)


def write_outputs(out_dir, result) -> dict[str, Path]:
    """Every output file of a FitResult into `out_dir`; returns name -> path."""
    out = Path(out_dir)
    rundir.before_write(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = {name: out / name for name in FILES}
    write_json(paths["params.json"], params_document(result.params, result.removed))
    save_png(paths["result.png"], result.image)
    save_png(paths["compare.png"], compare_image(result.target, result.initial, result.image))
    runs = {
        result.config.method: (result.times, result.errors, result.success["median_success_time_s"])
    }
    plot_convergence(
        paths["convergence.png"],
        runs,
        result.success["threshold"],
        f"{result.program.name}: {result.config.restarts} restarts",
    )
    write_history(paths["history.csv"], result.history)
    write_json(paths["summary.json"], result.summary())
    return paths


FILES = (
    "params.json",
    "result.png",
    "compare.png",
    "convergence.png",
    "history.csv",
    "summary.json",
)
