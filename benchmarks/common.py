"""Shared helpers for the benchmark scripts: the machine, timing, tables, RESULTS.md sections.

Benchmarks are scripts, not tests: they print numbers and never assert a wall-clock time.
Every figure worth quoting is a ratio against a peer measured in the same run, on the machine
named by `machine_line()`. Scripts import this module as `common` (run them as
`python benchmarks/<name>.py`, which puts this folder on sys.path).
"""

from __future__ import annotations

import os
import platform
import re
import resource
import statistics
import time
from collections.abc import Callable, Sequence
from pathlib import Path

RESULTS = Path(__file__).with_name("RESULTS.md")


def cpu_model() -> str:
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return platform.processor() or "unknown CPU"
    match = re.search(r"^model name\s*:\s*(.+)$", text, re.M)
    return match.group(1).strip() if match else "unknown CPU"


def cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def machine_line(with_jax: bool = True) -> str:
    """One line naming the machine and the library versions, for tables and RESULTS.md."""
    import numpy as np

    parts = [f"{cores()} cores ({cpu_model()})", f"Python {platform.python_version()}"]
    parts.append(f"NumPy {np.__version__}")
    if with_jax:
        import jax

        devices = ", ".join(sorted({d.platform for d in jax.devices()}))
        parts.append(f"JAX {jax.__version__} ({devices})")
    return ", ".join(parts)


def interleaved_times(
    cases: Sequence[tuple[str, Callable[[], object], int]], warmup: int
) -> dict[str, list[float]]:
    """Seconds per call for each (name, fn, repeats): warm-up calls, then round-robin repeats.

    Round-robin (one call of each case per round) spreads the noise of a shared machine over
    all cases alike, so ratios between them stay meaningful even when absolute times drift.
    `fn` must block until its result is ready.
    """
    for _, fn, _ in cases:
        for _ in range(warmup):
            fn()
    times: dict[str, list[float]] = {name: [] for name, _, _ in cases}
    for r in range(max(n for _, _, n in cases)):
        for name, fn, n in cases:
            if r < n:
                start = time.perf_counter()
                fn()
                times[name].append(time.perf_counter() - start)
    return times


def median(values: Sequence[float]) -> float:
    return statistics.median(values)


def timed(fn: Callable[[], object]) -> tuple[float, object]:
    """(seconds, result) of one call."""
    start = time.perf_counter()
    out = fn()
    return time.perf_counter() - start, out


def text_table(headers: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    cells = [[str(h) for h in headers]] + [[str(c) for c in row] for row in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) for r in cells]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def markdown_table(headers: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    lines = ["| " + " | ".join(str(h) for h in headers) + " |"]
    lines.append("|" + "|".join("---" for _ in headers) + "|")
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def update_section(name: str, body: str, path: Path = RESULTS) -> None:
    """Replace the text between `<!-- name:begin -->` and `<!-- name:end -->` (or append it).

    Only the generated part of a section lives between the markers; hand-written notes next
    to it survive a rerun.
    """
    begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
    block = f"{begin}\n{body.strip()}\n{end}"
    text = path.read_text() if path.exists() else ""
    if begin in text and end in text:
        head, rest = text.split(begin, 1)
        _, tail = rest.split(end, 1)
        text = head + block + tail
    else:
        text = text.rstrip() + ("\n\n" if text else "") + block + "\n"
    path.write_text(text)
    print(f"updated section {name!r} in {path}")


def cap_address_space(gigabytes: float) -> None:
    """Limit this process's address space, so a runaway XLA compile fails instead of swapping.

    Called by a child process on itself (setting it from the parent with preexec_fn is unsafe
    once JAX has started threads)."""
    cap = int(gigabytes * 2**30)
    resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
