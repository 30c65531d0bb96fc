"""Checkpoints of `dirax learn`: every model's NNX parameters and Adam state in one .npz.

Sits under the applications of `dirax.learn`. No Orbax (it pulls in a cloud stack): the
parameters (`network.state_arrays`), the best-validation parameters and the optimizer leaves
of each model are flat arrays, and `meta` (JSON) says what they were trained on: the program's
structural fingerprint, the feature layout's fingerprint, the tile size, seed, widths, the
step reached and the validation curves. `load` refuses a checkpoint whose program or layout
differs from the run's (LearnError), before anything is overwritten.
"""

from __future__ import annotations

import hashlib
import json
import zipfile
import zlib
from pathlib import Path

import numpy as np

from dirax.errors import LearnError
from dirax.optimize import rundir

CHECKPOINT = "checkpoint.npz"
FORMAT = 1


def program_fingerprint(program) -> str:
    """A hash of the program's graph structure (ops, arguments, edges by position, params)."""
    graph = program.graph
    position = {n.id: i for i, n in enumerate(graph.nodes)}
    parts = [f"axes={graph.axes}", ",".join(f"{p.name}:{p.size}" for p in graph.params)]
    for n in graph.nodes:
        parts.append(f"{n.op.name}({','.join(str(position[s.id]) for s in n.src)}){n.arg!r}")
    parts.append("out=" + ",".join(str(position[o.id]) for o in graph.outputs))
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:16]


def save(folder: Path, meta: dict, arrays: dict[str, np.ndarray]) -> Path:
    """Write the checkpoint through `rundir.atomic_write` (a crash mid-write keeps the previous
    one; the first write of a --force run replaces the earlier run only now)."""
    payload: dict[str, np.ndarray] = {"__meta__": np.array(json.dumps({"format": FORMAT, **meta}))}
    return rundir.atomic_write(
        folder / CHECKPOINT,
        lambda handle: np.savez(handle, **payload, **arrays),  # type: ignore[arg-type]
    )


def load(folder: Path, expected: dict) -> tuple[dict, dict[str, np.ndarray]]:
    """The checkpoint's meta and arrays, after checking `expected` (name -> value) against
    meta: the program, the layout, the size and the widths must be the run's."""
    path = folder / CHECKPOINT
    if not path.is_file():
        raise LearnError(f"--resume: no checkpoint in {str(folder)!r}; run without --resume")
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["__meta__"]))
            arrays = {k: data[k] for k in data.files if k != "__meta__"}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, zlib.error) as error:
        raise LearnError(f"{str(path)!r} is not a dirax learn checkpoint ({error})") from error
    _check(path, meta, expected)
    return meta, arrays


def _check(path: Path, meta: dict, expected: dict) -> None:
    # checkpoints from before the other applications are denoising runs
    application = meta.get("application", "denoise")
    if application != expected.get("application", "denoise"):
        raise LearnError(
            f"checkpoint {str(path)!r} is a `dirax learn {application}` run, this is "
            f"`dirax learn {expected.get('application')}`: resume it with `dirax learn "
            f"{application} ... --resume`, or give another --out to start a new run"
        )
    if meta.get("program_fingerprint") != expected["program_fingerprint"]:
        raise LearnError(
            f"checkpoint {str(path)!r} was trained on program {meta.get('program')!r} "
            f"(fingerprint {meta.get('program_fingerprint')}), not on {expected['program']!r} "
            f"(fingerprint {expected['program_fingerprint']}); resume with the program it was "
            "trained on, or give another --out to start a new run"
        )
    if meta.get("layout_fingerprint") != expected["layout_fingerprint"]:
        raise LearnError(
            f"checkpoint {str(path)!r} was trained on another trace layout "
            f"({meta.get('features')} {meta.get('layout_fingerprint')}, this run: "
            f"{expected['features']} {expected['layout_fingerprint']}); the channels the "
            "models read differ. Resume with the same trace options, or give another --out"
        )
    for key in ("task", "size", "widths"):
        if meta.get(key, {}) != expected.get(key, {}):
            raise LearnError(
                f"checkpoint {str(path)!r} has {key} {meta.get(key)}, this run "
                f"{expected.get(key)}; "
                "resume with the settings it was trained with, or give another --out"
            )
