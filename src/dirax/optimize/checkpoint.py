"""Checkpoints of a fit: the loop state in one .npz, written atomically, checked whole on resume.

Written next to the outputs every `checkpoint_seconds` and when a fit is interrupted, so a
kill loses at most one interval. A new checkpoint goes to a temporary file first and replaces
the old one only once complete (`rundir.atomic_write`: a failed write, a full disk say, removes
the temporary file and leaves the old checkpoint as it was).

A resume reads the whole file before anything is compiled and checks it against the fit it
will continue: that it is an .npz archive at all (not empty, not other bytes), its fingerprint
(program, target, size, method, restarts, ...), its schema (every array and scalar there, of
the right kind) and every array's shape against what `fit.initial_state` builds for this
objective (restarts x parameter values, the optimizer's state leaves). Anything wrong is one
FitError that names the file and the entry, and the file is left untouched.
"""

from __future__ import annotations

import io
import json
import math
import zipfile
import zlib
from pathlib import Path

import numpy as np

from dirax.errors import FitError
from dirax.optimize import rundir
from dirax.optimize.fit import HISTORY_KEYS, FitState

CHECKPOINT = "checkpoint.npz"
FORMAT = 1
_ARRAYS = ("u", "init_u", "best_u", "best_mse", "status", "stale_stages", "clock", "stage_best")
_SCALARS = ("iteration", "stage_index", "stage_iter", "stage_since", "wall")
_INTEGER_SCALARS = _SCALARS[:-1]


def save(directory, state: FitState, fingerprint: dict) -> Path:
    """Write `state` to directory/checkpoint.npz (via a temporary file)."""
    directory = Path(directory)
    rundir.before_write(directory)
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise FitError(f"cannot make the checkpoint folder {directory}: {error}") from None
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
    return rundir.atomic_write(
        directory / CHECKPOINT,
        lambda handle: np.savez(handle, **arrays),
        note="; the previous checkpoint there, if any, is unchanged",
    )


def load(directory, fingerprint: dict, objective=None) -> FitState:
    """The state saved in directory/checkpoint.npz; FitError when missing, corrupt, written
    by a different fit (another shader, target, size, method or restart count) or, given the
    `objective` it will continue, of other shapes than that fit's state."""
    path = Path(directory) / CHECKPOINT
    if not path.is_file():
        raise FitError(
            f"--resume {directory}: no {CHECKPOINT} there; start a new fit with --out {directory}"
        )
    meta, arrays = _read(path)
    _check_fingerprint(path, meta, fingerprint)
    _check_schema(path, meta, arrays)
    _check_shapes(path, meta, arrays, _expected_shapes(path, objective, meta, arrays))
    state = FitState(
        **{name: arrays[name] for name in _ARRAYS},
        opt_leaves=[arrays[f"opt_{i}"] for i in range(meta["opt_leaves"])],
        improved_in_stage=arrays["improved_in_stage"],
        **{name: meta[name] for name in _SCALARS},
    )
    state.history = {key: list(arrays[f"history_{key}"]) for key in HISTORY_KEYS}
    return state


def _corrupt(path: Path, detail: str) -> FitError:
    return FitError(
        f"{path} is corrupt: {detail}; it was left untouched. Delete it, or fit into another "
        "--out directory, to start over"
    )


def _read(path: Path) -> tuple[dict, dict]:
    """(meta, arrays) of the archive at `path`, every array read; FitError when it is not one."""
    try:
        data = path.read_bytes()
    except OSError as error:
        raise FitError(f"cannot read {path}: {error.strerror or error}") from None
    if not data:
        raise _corrupt(path, "it is empty (0 bytes)")
    if not zipfile.is_zipfile(io.BytesIO(data)):
        raise _corrupt(path, f"it is not an .npz archive (it starts with {data[:8]!r})")
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as archive:
            arrays = {name: archive[name] for name in archive.files}
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zlib.error) as error:
        raise _corrupt(path, f"{type(error).__name__}: {error}") from None
    if "meta" not in arrays:
        raise _corrupt(path, "it has no 'meta' entry (it was not written by dirax fit)")
    try:
        meta = json.loads(arrays.pop("meta").tobytes().decode())
    except (UnicodeDecodeError, json.JSONDecodeError, ValueError) as error:
        raise _corrupt(path, f"its 'meta' entry is not JSON ({error})") from None
    if not isinstance(meta, dict):
        raise _corrupt(path, f"its 'meta' entry is a {type(meta).__name__}, not an object")
    return meta, arrays


def _check_fingerprint(path: Path, meta: dict, fingerprint: dict) -> None:
    if meta.get("format") != FORMAT:
        raise FitError(f"{path}: checkpoint format {meta.get('format')!r} is not {FORMAT}")
    saved = meta.get("fingerprint")
    if not isinstance(saved, dict):
        raise _corrupt(path, "its fingerprint (which fit wrote it) is missing")
    different = sorted(k for k in fingerprint if saved.get(k) != fingerprint[k])
    if different:
        detail = ", ".join(
            f"{k}: saved {saved.get(k)!r}, now {fingerprint[k]!r}" for k in different
        )
        raise FitError(
            f"{path} was written by a different fit ({detail}); resume with the same settings "
            "or fit into another --out directory"
        )


# the kind of number each array holds (numpy dtype kinds): floats, integers or booleans
_KINDS = {
    **dict.fromkeys(("u", "init_u", "best_u", "best_mse", "clock", "stage_best"), "f"),
    **dict.fromkeys(("status", "stale_stages", "history_iteration", "history_stage"), "iu"),
    **dict.fromkeys(("history_time", "history_loss", "history_mse", "history_noisy_mse"), "f"),
    "improved_in_stage": "b",
    "history_running": "b",
}
_KIND_NAMES = {"f": "floating-point numbers", "iu": "integers", "b": "booleans"}


def _check_schema(path: Path, meta: dict, arrays: dict) -> None:
    """Every scalar of `meta` an integer >= 0 (wall a finite number >= 0), every array there
    and holding the right kind of numbers; arrays cast to the dtypes the loop uses."""
    for name in (*_INTEGER_SCALARS, "opt_leaves"):
        value = meta.get(name)
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise _corrupt(path, f"'{name}' must be an integer >= 0, got {value!r}")
    wall = meta.get("wall")
    if isinstance(wall, bool) or not isinstance(wall, (int, float)) or not math.isfinite(wall):
        raise _corrupt(path, f"'wall' must be a finite number of seconds, got {wall!r}")
    if wall < 0:
        raise _corrupt(path, f"'wall' must be >= 0 seconds, got {wall!r}")
    names = [*_ARRAYS, "improved_in_stage", *(f"history_{k}" for k in HISTORY_KEYS)]
    names += [f"opt_{i}" for i in range(meta["opt_leaves"])]
    for name in names:
        if name not in arrays:
            raise _corrupt(path, f"the array '{name}' is missing")
        array = arrays[name]
        kind = _KINDS.get(name, "biuf")  # optimizer leaves: any number
        empty_history = name.startswith("history_") and array.size == 0
        if array.dtype.kind not in kind and not empty_history:
            wanted = _KIND_NAMES.get(kind, "numbers")
            raise _corrupt(path, f"'{name}' must hold {wanted}, got dtype {array.dtype}")
    if not np.isin(arrays["status"], (0, 1, 2)).all():
        raise _corrupt(path, "'status' must hold 0 (running), 1 (stalled) or 2 (dropped)")
    for name, dtype in (("u", np.float32), ("init_u", np.float32), ("best_u", np.float32),
                        ("status", np.int8), ("stale_stages", np.int32)):  # fmt: skip
        arrays[name] = arrays[name].astype(dtype)


def _expected_shapes(path: Path, objective, meta: dict, arrays: dict) -> dict[str, tuple]:
    """name -> the shape the fit builds: from `objective` when given (restarts x values of
    its parameter space, the optimizer's leaves, whose dtypes are checked and cast here too),
    else from the saved `u` itself (the arrays must agree with one another)."""
    if objective is not None:
        restarts, values = objective.config.restarts, objective.space.size
        optimizer = _optimizer_leaves(objective, restarts, values)
    else:
        u = arrays["u"]
        if u.ndim != 2:
            raise _corrupt(path, f"'u' has shape {u.shape}, not restarts x values")
        restarts, values = u.shape
        optimizer = {
            f"opt_{i}": (arrays[f"opt_{i}"].shape, None) for i in range(meta["opt_leaves"])
        }
    rows = meta["iteration"]
    shapes: dict[str, tuple[int, ...]] = {n: (restarts, values) for n in ("u", "init_u", "best_u")}
    shapes |= {name: (restarts,) for name in (*_ARRAYS[3:], "improved_in_stage")}
    shapes |= {f"history_{key}": (rows,) for key in ("iteration", "stage")}
    shapes |= {f"history_{k}": (rows, restarts) for k in HISTORY_KEYS[2:]}
    return {name: (shape, None) for name, shape in shapes.items()} | optimizer


def _optimizer_leaves(objective, restarts: int, values: int) -> dict[str, tuple]:
    """opt_i -> (shape, dtype) of the batched optimizer state `fit.initial_state` makes
    (traced only, not run)."""
    import jax

    example = jax.ShapeDtypeStruct((restarts, values), np.float32)
    leaves = jax.tree.leaves(jax.eval_shape(jax.vmap(objective.optimizer.init), example))
    return {f"opt_{i}": (tuple(leaf.shape), np.dtype(leaf.dtype)) for i, leaf in enumerate(leaves)}


def _check_shapes(path: Path, meta: dict, arrays: dict, expected: dict) -> None:
    leaves = sum(name.startswith("opt_") for name in expected)
    if leaves != meta["opt_leaves"]:
        raise _corrupt(
            path,
            f"it holds {meta['opt_leaves']} optimizer state arrays, this fit's optimizer has "
            f"{leaves}",
        )
    for name, (shape, dtype) in expected.items():
        array = arrays[name]
        if name.startswith("history_") and meta["iteration"] == 0 and array.size == 0:
            continue  # no iteration yet: np.asarray([]) has shape (0,)
        if tuple(array.shape) != tuple(shape):
            raise _corrupt(
                path,
                f"'{name}' has shape {tuple(array.shape)}, this fit builds {tuple(shape)} "
                f"({_shape_reason(name)})",
            )
        if dtype is not None:
            if (dtype.kind in "iu") != (array.dtype.kind in "iu"):
                raise _corrupt(path, f"'{name}' has dtype {array.dtype}, this fit uses {dtype}")
            arrays[name] = array.astype(dtype)


def _shape_reason(name: str) -> str:
    if name.startswith("history_"):
        return "one row per iteration done, a column per restart"
    if name.startswith("opt_"):
        return "the optimizer's state of every restart"
    if name in ("u", "init_u", "best_u"):
        return "restarts x parameter values; have the program's parameters changed since?"
    return "one value per restart"


__all__ = ["CHECKPOINT", "FORMAT", "load", "save"]
