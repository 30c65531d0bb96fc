"""Run folders: the --out folder of a fit, compare, fit-sequence, smooth --tune, synth-fit or
learn run, claimed before the work starts and written atomically, so that no run overwrites
another by accident.

Sits in the applications layer (`dirax.optimize`), below the commands of `dirax.cli` that take
--out (each wraps its run in `claim`) and beside the writers of run files (`checkpoint`,
`report`, `compare`, `sequence`, `dirax.tune.report`, `dirax.audio.report`,
`dirax.audio.procedure`'s checkpoint, and `dirax.learn`'s checkpoint, whitening and report),
which call `before_write` before their first file and write through `atomic_write`. A later
command that writes a run folder adds a `RunKind` to `RUN_KINDS` and does the same.

What `claim(folder, command, force=, resume=)` checks before any work (each a `OutputError`
naming the path, so the CLI prints `dirax: error: ...` and exits 2):

- the path is a folder or can be made one (not a file, not under a file);
- the folder is writable: a probe file is written (and fsynced) and removed, so a read-only
  folder or a full disk is reported before minutes of compiling, not after the loop;
- without `resume`, the folder holds no earlier run: no top-level file or folder that some
  `RunKind` writes (a fit's checkpoint alone counts). It refuses, naming `--resume` (where a
  checkpoint can be continued) and `--force`, or asks for another folder.

How `--force` replaces an earlier run without losing it to a Ctrl-C or a crash: nothing moves
when the run starts. The folder is registered as pending; the first write of the new run
(`before_write`, from the writers above) moves the old run's entries into the hidden folder
`DIR/.dirax-replaced-PID` (one rename each, same file system), and once that first file is
complete (`atomic_write`) the hidden folder is deleted. So:

- the new run ends before writing anything (an error, Ctrl-C while compiling, kill -9): the
  old files were never touched;
- its first write fails (a full disk): the old entries are put back, the replacement pending;
- its first file is complete (the first checkpoint of a fit, or the outputs): only then are
  the old files gone, and no file of the two runs is mixed with the other's;
- a crash between the move and that first file leaves the old run in `.dirax-replaced-PID`,
  which itself counts as a run entry: the next run refuses without --force again, and the
  old files are there to move back by hand.

Entries no run writes (the user's own files) are never moved, and `cache/` of a smooth run (a
ground-truth cache keyed by content) is kept. A folder the claim created is removed again
when the run wrote nothing into it.

Every write is atomic: `atomic_write` writes `NAME.tmp`, fsyncs it and renames it over NAME;
on any failure (ENOSPC, EACCES, Ctrl-C) the temporary file is removed and NAME is unchanged.
"""

from __future__ import annotations

import contextlib
import errno
import fnmatch
import os
import shutil
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

from dirax.errors import OutputError

FORCE_HELP = (
    "replace the earlier run in --out (its files go only once this run writes its first; "
    "without --force such a folder is refused)"
)
TMP_SUFFIX = ".tmp"
ASIDE_PREFIX = ".dirax-replaced-"  # the old run's entries, on their way out (see above)
PROBE_PREFIX = ".dirax-probe-"
PROBE_BYTES = 64 * 1024  # enough that a full disk cannot hide it in a partly filled block


@dataclass(frozen=True)
class RunKind:
    """What one command writes at the top of its run folder: `records` are the files that
    tell its runs apart (the first found names the kind), `entries` every name or glob
    pattern it writes (folders included)."""

    command: str
    what: str  # "a fit", for messages
    records: tuple[str, ...]
    entries: tuple[str, ...]
    resumable: str | None = None  # the file `--resume` continues from, if any


FIT_FILES = (
    "params.json",
    "result.png",
    "compare.png",
    "convergence.png",
    "history.csv",
    "summary.json",
)
# the method folders of `dirax compare` (`optimize.compare.METHODS`; a test keeps them equal)
COMPARE_METHODS = ("ours", "o-wo", "fd", "spsa", "ad", "cma-es", "nelder-mead", "powell")

# what `dirax synth-fit` writes (`audio.report.write_outputs`, `audio.procedure.save_checkpoint`)
SYNTH_FIT_FILES = (
    "best.wav",
    "best_[0-9]*.wav",
    "params.json",
    "spectrograms.png",
    "convergence.png",
    "history.csv",
    "summary.json",
)

# what `dirax synth-compare` writes (`audio.compare.write_outputs`)
SYNTH_COMPARE_FILES = ("summary.json", "table.md", "convergence.png", "best_[a-z]*.wav")

# what `dirax learn denoise` writes (`learn.report`, `learn.checkpoint.save`, the whitening of
# `learn.denoise`)
LEARN_FILES = ("checkpoint.npz", "whitening.npz", "summary.json", "compare.png", "curves.png")

RUN_KINDS = (
    # before "compare" (both write table.md): its best_METHOD.wav tell it apart
    RunKind(
        "synth-compare",
        "a synth-compare run",
        ("best_[a-z]*.wav",),
        SYNTH_COMPARE_FILES,
    ),
    RunKind(
        "compare",
        "a compare run",
        ("compare.json", "table.md"),
        ("compare.json", "table.md", "convergence.png", *COMPARE_METHODS),
    ),
    RunKind(
        "fit-sequence",
        "a fit-sequence run",
        ("sequence.json", "keyframe_[0-9]*"),
        ("sequence.json", "strip.png", "keyframe_[0-9]*"),
    ),
    RunKind(
        "smooth",
        "a smooth --tune run",
        ("front.json", "variant_[0-9]*.json"),
        ("front.json", "rules.md", "pareto.png", "strip.png", "variant_[0-9]*.json"),
    ),
    # before "fit": both write checkpoint.npz and summary.json; the whitening and the validation
    # curves are learn's alone (an interrupted colour-only run, a checkpoint alone, is not told
    # apart: --resume checks whose checkpoint it is)
    RunKind(
        "learn",
        "a learn run",
        ("whitening.npz", "curves.png"),
        LEARN_FILES,
        resumable="checkpoint.npz",
    ),
    # before "fit": both write checkpoint.npz, params.json and summary.json; a synth fit's
    # sounds and spectrograms tell it apart (an interrupted one, a checkpoint alone, does not)
    RunKind(
        "synth-fit",
        "a synth-fit run",
        ("best.wav", "spectrograms.png"),
        ("checkpoint.npz", *SYNTH_FIT_FILES),
        resumable="checkpoint.npz",
    ),
    RunKind(
        "fit",
        "a fit",
        ("checkpoint.npz", "summary.json", "params.json"),
        ("checkpoint.npz", *FIT_FILES),
        resumable="checkpoint.npz",
    ),
)


def _matches(name: str, patterns) -> bool:
    return any(
        fnmatch.fnmatchcase(name, p) or fnmatch.fnmatchcase(name, p + ".tmp*") for p in patterns
    )


def run_entries(folder) -> list[Path]:
    """The top-level files and folders of `folder` that some run wrote (sorted by name)."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    patterns = [p for kind in RUN_KINDS for p in kind.entries]
    return sorted(
        (
            entry
            for entry in folder.iterdir()
            if entry.name.startswith(ASIDE_PREFIX) or _matches(entry.name, patterns)
        ),
        key=lambda entry: entry.name,
    )


def run_kind(folder) -> RunKind | None:
    """The kind of run `folder` holds (by its record files), None when it holds none."""
    names = [entry.name for entry in run_entries(folder)]
    for kind in RUN_KINDS:
        if any(fnmatch.fnmatchcase(name, p) for p in kind.records for name in names):
            return kind
    return None


def _listing(entries: list[Path], shown: int = 4) -> str:
    names = [e.name + ("/" if e.is_dir() else "") for e in entries]
    more = f" and {len(names) - shown} more" if len(names) > shown else ""
    return ", ".join(names[:shown]) + more


def _resumable_by(command: str, kind: RunKind | None, entries: list[Path]) -> str | None:
    """The file of `folder` that `command --resume` continues: that of a run of its own kind,
    or a checkpoint alone (an interrupted fit or synth-fit: both write checkpoint.npz, and
    --resume checks whose it is)."""
    own = next((k.resumable for k in RUN_KINDS if k.command == command and k.resumable), None)
    if kind is None or own is None:
        return None
    if kind.command == command or [e.name for e in entries] == [own]:
        return own
    return None


def refusal(folder: Path, command: str, entries: list[Path]) -> str:
    """Why `command` does not write into `folder`, and the three ways on."""
    kind = run_kind(folder)
    what = kind.what if kind else "files of an earlier run"
    ways = []
    resumable = _resumable_by(command, kind, entries)
    if resumable and (folder / resumable).is_file():
        ways.append(f"continue it with --resume {folder}")
    ways.append("replace it with --force (its files go once the new run writes its first)")
    ways.append("give another --out folder")
    asides = [e.name for e in entries if e.name.startswith(ASIDE_PREFIX)]
    stopped = (
        f" ({asides[0]} holds an earlier run that a --force run stopped replacing)"
        if asides
        else ""
    )
    return (
        f"--out {folder} already holds {what} ({_listing(entries)}){stopped}; dirax {command} "
        f"does not overwrite it: {', '.join(ways[:-1])}, or {ways[-1]}"
    )


# --- claiming a folder ------------------------------------------------------------------------

_PENDING: dict[Path, str] = {}  # resolved folder -> the command whose --force replaces it
_ASIDE: dict[Path, Path] = {}  # resolved folder -> where its old run waits for the first write
_LOCK = threading.Lock()


@contextmanager
def claim(folder, command: str, *, force: bool = False, resume: bool = False) -> Iterator[Path]:
    """Check `folder` for a run of `command` (see the module docstring) and hold it while the
    run goes on: a `with` block around the whole run. Yields the folder as a Path."""
    folder = Path(folder)
    if force and resume:
        raise OutputError(
            f"--force replaces the run in {folder} and --resume continues it; give one of them"
        )
    created = _check_folder(folder, create=not resume, flag="--resume" if resume else "--out")
    key = folder.resolve()
    try:
        check_writable(folder)
        entries = [] if resume else run_entries(folder)
        if entries and not force:
            raise OutputError(refusal(folder, command, entries))
        if entries:
            with _LOCK:
                _PENDING[key] = command
        yield folder
    finally:
        _release(key)
        _remove_if_empty(created)


def _release(folder: Path) -> None:
    """The end of a claim: a replacement that never started is dropped (the old run stays);
    one whose first write did not complete is settled by what is in the folder now."""
    with _LOCK:
        _PENDING.pop(folder, None)
        aside = _ASIDE.pop(folder, None)
        if aside is None:
            return
        if [e for e in run_entries(folder) if e != aside]:
            shutil.rmtree(aside, ignore_errors=True)  # the new run wrote: it replaced the old
        else:
            _restore(folder, aside)


def _check_folder(folder: Path, *, create: bool, flag: str) -> list[Path]:
    """Refuse a path that cannot be a folder; make it (and missing parents) when `create`.
    Returns the folders made, outermost first."""
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"{flag} {folder}: it is a file, not a folder; give a folder path")
    if folder.is_dir():
        return []
    if not create:
        raise OutputError(
            f"{flag} {folder}: there is no such folder; start a new run with --out {folder}"
        )
    missing = [p for p in (folder, *folder.parents) if not p.exists()][::-1]
    for path in missing:
        try:
            path.mkdir()
        except OSError as error:
            _remove_if_empty(missing[: missing.index(path)])
            blocker = next((p for p in path.parents if p.exists()), path)
            detail = "a file is in the way" if not blocker.is_dir() else _reason(error)
            raise OutputError(
                f"{flag} {folder}: cannot make the folder {path} ({detail} at {blocker}); "
                "give another folder"
            ) from None
    return missing


def _remove_if_empty(created: list[Path]) -> None:
    for path in reversed(created):
        try:
            path.rmdir()
        except OSError:
            return  # something was written there (or it went): keep it and its parents


def check_writable(folder) -> None:
    """Write a probe file of PROBE_BYTES into `folder` (fsynced) and remove it; an
    OutputError naming the folder when it cannot (read-only, full disk, no permission)."""
    folder = Path(folder)
    probe = folder / f"{PROBE_PREFIX}{os.getpid()}"
    try:
        with _open_tmp(probe) as handle:
            handle.write(bytes(PROBE_BYTES))
            handle.flush()
            os.fsync(handle.fileno())
    except OSError as error:
        raise OutputError(
            f"cannot write into {folder}: {_reason(error)}; nothing was started. {_remedy(error)}"
        ) from None
    finally:
        _discard(probe)


def before_write(path) -> None:
    """Called by every writer of run files before it writes into (or under) `path`: when a
    --force claim on that folder is pending, the old run's entries are moved aside now (and
    deleted once a file of the new run is complete, `_after_write`)."""
    target = Path(path).resolve()
    with _LOCK:
        folder = _claimed(target, _PENDING)
        if folder is None:
            return
        _PENDING.pop(folder)
        _ASIDE[folder] = _move_aside(folder)


def _claimed(target: Path, table: dict) -> Path | None:
    return next((p for p in (target, *target.parents) if p in table), None)


def _after_write(path: Path, done: bool) -> None:
    """A file under a folder whose old run is aside was written (`done`) or failed to be:
    the old run is deleted, or put back and the replacement pending again."""
    with _LOCK:
        folder = _claimed(path.resolve(), _ASIDE)
        if folder is None:
            return
        aside = _ASIDE.pop(folder)
        if done:
            shutil.rmtree(aside, ignore_errors=True)
        else:
            _restore(folder, aside)
            _PENDING[folder] = "again"


def _move_aside(folder: Path) -> Path:
    aside = folder / f"{ASIDE_PREFIX}{os.getpid()}"
    try:
        aside.mkdir(exist_ok=True)
        for entry in run_entries(folder):
            if entry != aside:
                os.replace(entry, aside / entry.name)
    except OSError as error:
        raise OutputError(
            f"cannot move the earlier run in {folder} aside ({_reason(error)}); its files are "
            f"in {folder} and {aside}"
        ) from None
    return aside


def _restore(folder: Path, aside: Path) -> None:
    """Put the old run's entries back (where the new run left no entry of the same name)."""
    for entry in aside.iterdir():
        with contextlib.suppress(OSError):  # an empty folder of the new run is replaced
            os.replace(entry, folder / entry.name)
    with contextlib.suppress(OSError):
        aside.rmdir()  # left (a run entry itself) when something could not go back


# --- atomic writes ----------------------------------------------------------------------------


def _open_tmp(path: Path) -> BinaryIO:
    """Open a new temporary file for writing (the one place writes start: tests replace it)."""
    return open(path, "wb")  # noqa: SIM115 (closed by the caller's with block)


def _discard(path: Path) -> None:
    with contextlib.suppress(OSError):  # the message about the failed write matters more
        path.unlink(missing_ok=True)


def atomic_write(path, write: Callable[[BinaryIO], object], note: str = "") -> Path:
    """Write `path` through `write(handle)` on a temporary file, fsynced, then renamed over
    `path`. On failure the temporary file is removed, `path` is as it was and an OSError
    becomes an OutputError naming it (`note` is added to its message)."""
    path = Path(path)
    before_write(path.parent)
    tmp = path.with_name(path.name + TMP_SUFFIX)
    try:
        with _open_tmp(tmp) as handle:
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException as error:
        _discard(tmp)
        _after_write(path, done=False)
        if isinstance(error, OSError):
            raise OutputError(
                f"cannot write {path}: {_reason(error)}; no partial file was left{note}. "
                f"{_remedy(error)}"
            ) from None
        raise
    _after_write(path, done=True)
    return path


def write_bytes(path, data: bytes, note: str = "") -> Path:
    return atomic_write(path, lambda handle: handle.write(data), note)


def write_text(path, text: str, note: str = "") -> Path:
    return write_bytes(path, text.encode("utf-8"), note)


def _reason(error: OSError) -> str:
    if error.errno == errno.ENOSPC:
        return "the disk is full (no space left on device)"
    if error.errno == errno.EROFS:
        return "the file system is read-only"
    if error.errno in (errno.EACCES, errno.EPERM):
        return "permission denied"
    return error.strerror or str(error)


def _remedy(error: OSError) -> str:
    if error.errno == errno.ENOSPC:
        return "Free some space, or give an --out folder on another disk, and run again"
    return "Give an --out folder you can write to, and run again"


__all__ = [
    "ASIDE_PREFIX",
    "COMPARE_METHODS",
    "FIT_FILES",
    "LEARN_FILES",
    "RUN_KINDS",
    "SYNTH_FIT_FILES",
    "RunKind",
    "atomic_write",
    "before_write",
    "check_writable",
    "claim",
    "refusal",
    "run_entries",
    "run_kind",
    "write_bytes",
    "write_text",
]
