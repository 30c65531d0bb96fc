"""Checkpoints of a fit: the loop state in one .npz, written atomically, checked on resume.

Written next to the outputs every `checkpoint_seconds` and when a fit is interrupted, so a
kill loses at most one interval. A new checkpoint goes to a temporary file first and replaces
the old one only once complete; a resume that finds a corrupt or mismatched checkpoint stops
with a message and leaves the file as it was.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

from dirax.errors import FitError
from dirax.optimize.fit import HISTORY_KEYS, FitState

CHECKPOINT = "checkpoint.npz"
FORMAT = 1
_ARRAYS = ("u", "init_u", "best_u", "best_mse", "status", "stale_stages", "clock", "stage_best")
_SCALARS = ("iteration", "stage_index", "stage_iter", "stage_since", "wall")


def save(directory, state: FitState, fingerprint: dict) -> Path:
    """Write `state` to directory/checkpoint.npz (via a temporary file)."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    arrays = {name: getattr(state, name) for name in _ARRAYS}
    arrays["improved_in_stage"] = state.improved_in_stage
    for i, leaf in enumerate(state.opt_leaves):
        arrays[f"opt_{i}"] = leaf
    for key in HISTORY_KEYS:
        arrays[f"history_{key}"] = np.asarray(state.history[key])
    meta = {
        "format": FORMAT,
        "fingerprint": fingerprint,
        "opt_leaves": len(state.opt_leaves),
        **{name: getattr(state, name) for name in _SCALARS},
    }
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    path = directory / CHECKPOINT
    tmp = directory / (CHECKPOINT + ".tmp")
    with open(tmp, "wb") as handle:
        np.savez(handle, **arrays)
    tmp.replace(path)
    return path


def load(directory, fingerprint: dict) -> FitState:
    """The state saved in directory/checkpoint.npz; FitError when missing, corrupt or written
    by a different fit (another shader, target, size, method or restart count)."""
    path = Path(directory) / CHECKPOINT
    if not path.is_file():
        raise FitError(
            f"--resume {directory}: no {CHECKPOINT} there; start a new fit with --out {directory}"
        )
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(bytes(data["meta"]).decode())
            arrays = {k: data[k] for k in data.files}
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, json.JSONDecodeError) as error:
        raise FitError(
            f"{path} is corrupt ({type(error).__name__}: {error}); it was left untouched. "
            "Delete it, or fit into another --out directory, to start over"
        ) from None
    if meta.get("format") != FORMAT:
        raise FitError(f"{path}: checkpoint format {meta.get('format')!r} is not {FORMAT}")
    saved = meta.get("fingerprint", {})
    different = sorted(k for k in fingerprint if saved.get(k) != fingerprint[k])
    if different:
        detail = ", ".join(
            f"{k}: saved {saved.get(k)!r}, now {fingerprint[k]!r}" for k in different
        )
        raise FitError(
            f"{path} was written by a different fit ({detail}); resume with the same settings "
            "or fit into another --out directory"
        )
    try:
        state = FitState(
            **{name: arrays[name] for name in _ARRAYS},
            opt_leaves=[arrays[f"opt_{i}"] for i in range(meta["opt_leaves"])],
            improved_in_stage=arrays["improved_in_stage"],
            **{name: meta[name] for name in _SCALARS},
        )
        state.history = {key: list(arrays[f"history_{key}"]) for key in HISTORY_KEYS}
    except KeyError as error:
        raise FitError(f"{path} is corrupt (missing {error}); it was left untouched") from None
    return state
