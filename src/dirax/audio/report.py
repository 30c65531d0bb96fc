"""The files a synth fit writes (`dx.audio.fit(out=...)`, `dirax synth-fit --out`).

The last step of the audio pipeline: best.wav and best_2..4.wav (16-bit PCM at the target
file's own rate, level and length), best_finetuned.wav after a finetune (§4.4.5), params.json
(what `dirax synth-render` reads back), spectrograms.png (target | result on a log-frequency
axis, one colour scale), convergence.png (each restart's weighted loss against its own clock,
and the median), history.csv (one row per iteration and restart, every term at every window)
and summary.json. Every file is written
through `dirax.optimize.rundir` (atomic; a `--force` run replaces the old one only here).
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np

from dirax.audio.losses import TERMS, stft
from dirax.audio.wav import write_like_source
from dirax.optimize import rundir

PARAMS_FORMAT = 1
SPECTROGRAM_WINDOW, SPECTROGRAM_HOP = 1024, 256


def params_document(result, params: dict) -> dict:
    """params.json: the synth and its options, the working rate and length, the values."""
    to_dict = getattr(getattr(result.synth, "options", None), "to_dict", None)
    return {
        "format": PARAMS_FORMAT,
        "synth": "fm" if hasattr(result.synth, "branches") else getattr(result.synth, "name", "?"),
        "options": to_dict() if to_dict is not None else {},
        "rate": int(result.target.rate),
        "samples": int(len(result.target.audio)),
        "params": params,
    }


def write_outputs(out, result) -> dict[str, Path]:
    """Write every output file into `out` (created); name -> path."""
    out = Path(out)
    rundir.before_write(out)  # a --force claim moves the earlier run aside now, not before
    out.mkdir(parents=True, exist_ok=True)
    files = {}
    for k, audio in enumerate(result.selected_audio):
        name = "best.wav" if k == 0 else f"best_{k + 1}.wav"
        files[name] = write_like_source(out / name, audio, result.target)
    if result.finetuned is not None:  # §4.4.5: the best result with the impulse onset
        path = out / "best_finetuned.wav"
        files["best_finetuned.wav"] = write_like_source(path, result.finetuned.audio, result.target)
    files["params.json"] = _write_json(out / "params.json", params_document(result, result.params))
    files["spectrograms.png"] = plot_spectrograms(
        out / "spectrograms.png", result.target.audio, result.audio, result.target.rate
    )
    files["convergence.png"] = plot_convergence(
        out / "convergence.png", result.times, result.losses
    )
    files["history.csv"] = write_history(out / "history.csv", result)
    files["summary.json"] = _write_json(out / "summary.json", result.summary())
    return files


def _write_json(path: Path, document: dict) -> Path:
    return rundir.write_text(path, json.dumps(document, indent=2) + "\n")


def spectrogram_db(audio: np.ndarray) -> np.ndarray:
    """(bins, frames) magnitude in dB (normalised STFT, floor -100 dB)."""
    mag = np.abs(
        np.asarray(
            stft(
                np.asarray(audio, np.float32), SPECTROGRAM_WINDOW, SPECTROGRAM_HOP, normalized=True
            )
        )
    )
    return 20 * np.log10(np.maximum(mag, 1e-5)).T


def plot_spectrograms(path: Path, target: np.ndarray, result: np.ndarray, rate: int) -> Path:
    """Target | result side by side: log-frequency axis, the same dB colour scale."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pictures = [spectrogram_db(target), spectrogram_db(result)]
    top = max(float(p.max()) for p in pictures)
    vmin, vmax = top - 80.0, top
    freqs = np.linspace(0, rate / 2, pictures[0].shape[0])
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True, constrained_layout=True)
    for ax, picture, title in zip(axes, pictures, ("target", "result (best.wav)"), strict=True):
        times = np.arange(picture.shape[1]) * SPECTROGRAM_HOP / rate
        mesh = ax.pcolormesh(
            times, freqs[1:], picture[1:], vmin=vmin, vmax=vmax, shading="auto", cmap="magma"
        )
        ax.set_yscale("log")
        ax.set_ylim(max(20.0, freqs[1]), rate / 2)
        ax.set_title(title)
        ax.set_xlabel("time (s)")
    axes[0].set_ylabel("frequency (Hz)")
    fig.colorbar(mesh, ax=axes, label="dB (one scale for both)")
    try:
        rundir.atomic_write(path, lambda handle: fig.savefig(handle, format="png", dpi=100))
    finally:
        plt.close(fig)
    return path


def plot_convergence(path: Path, times: np.ndarray, losses: np.ndarray) -> Path:
    """One thin line per restart (weighted loss against its clock) and the median (bold)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    for r in range(losses.shape[1] if losses.ndim == 2 else 0):
        ax.plot(times[:, r], losses[:, r], color="tab:blue", alpha=0.3, linewidth=0.8)
    if losses.size:
        with np.errstate(all="ignore"):
            median = np.nanmedian(np.where(np.isfinite(losses), losses, np.nan), axis=1)
        ax.plot(np.nanmedian(times, axis=1), median, color="black", linewidth=2, label="median")
        ax.legend()
    ax.set_yscale("log")
    ax.set_xlabel("seconds per restart")
    ax.set_ylabel("weighted loss")
    try:
        rundir.atomic_write(path, lambda handle: fig.savefig(handle, format="png", dpi=100))
    finally:
        plt.close(fig)
    return path


def write_history(path: Path, result) -> Path:
    """iteration, restart, time, loss, then every term at every window (empty once stopped)."""
    history = result.history
    windows = result.config.windows
    columns = [f"{t}_{w}" for t in TERMS for w in windows]
    handle = io.StringIO(newline="")
    writer = csv.writer(handle)
    writer.writerow(["iteration", "restart", "time_s", "loss", *columns])
    for i, iteration in enumerate(history["iteration"]):
        for r in range(len(history["loss"][i])):
            loss = history["loss"][i][r]
            if not np.isfinite(loss):
                continue
            terms = np.asarray(history["terms"][i][r]).reshape(-1)
            writer.writerow(
                [
                    int(iteration),
                    r,
                    f"{history['time'][i][r]:.4f}",
                    f"{loss:.6g}",
                    *(f"{v:.6g}" for v in terms),
                ]
            )
    return rundir.write_text(path, handle.getvalue())


__all__ = [
    "params_document",
    "plot_convergence",
    "plot_spectrograms",
    "write_history",
    "write_outputs",
]
