"""How much memory evaluating a graph over a grid takes, and how much this machine has.

Part of the backends layer: it reads the graph and the tiling the array backends use
(`grid.plan_tile_shape`, the tile sizes of `numpy_ref` and `jax.dense`) and imports no
backend module at import time. `dirax.compile.memory_estimate` applies it to a program; the API
(`Program.render(max_memory=)`) and the CLI (`--max-memory`) refuse a request whose estimate
exceeds the limit before anything is allocated, instead of dying inside XLA (SIGABRT), in a
MemoryError traceback or by swapping.

The model, per evaluation of `batch` parameter sets (a fit's restarts):

    fields        field outputs x grid samples x item size x copies (`FIELD_COPIES`)
    working set   per tile: the largest sum, along the linearized graph, of the values alive
                  at once, each as many samples as the tile has along the axes it varies over
                  (a value of x alone is one row), times the item size

Measured for `circle` on a 2-core CPU box (peak resident memory a subprocess adds while
`dirax render` runs; tests/errors/test_errors_memory.py holds it within a factor 2): the
estimate is 1.3-1.7x the peak at 2000x2000 and 4000x4000 on both backends, and at 20000x20000
(jax) it said 11.6 GiB where the render peaked at 9.2 GiB (301 s). It adds up parts that are
not all alive at once, so it errs on the safe side.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from functools import lru_cache

from dirax.backends.common import output_roles
from dirax.backends.grid import plan_tile_shape
from dirax.errors import MemoryLimitError
from dirax.ir.graph import Graph, sums_of
from dirax.ir.ops import Op

# copies of the field outputs each backend holds at its peak. Measured on CPU for circle at
# 4000x4000 (ru_maxrss): one for both; XLA writes the assembled tiles in place and the host
# array shares the device buffer
FIELD_COPIES = {"jax": 1, "numpy": 1}
# the default tile sizes of the backends (numpy_ref.DEFAULT_TILE_SAMPLES, jax.dense's
# auto_tile_samples), repeated here so that an estimate imports neither JAX nor a backend
NUMPY_TILE_SAMPLES = 2**18
JAX_TILE_SAMPLES = 2**20
JAX_LARGE_GRAPH = (1000, 2**15)  # (nodes, tile samples)
JAX_MANY_SUMS = (16, 2**18)  # (summed outputs, tile samples)

_UNITS = {"": 1, "B": 1, "K": 2**10, "M": 2**20, "G": 2**30, "T": 2**40}
_MEMORY = re.compile(r"\s*(\d+(?:\.\d*)?|\.\d+)\s*([KMGT]?)(?:I?B)?\s*", re.IGNORECASE)


@dataclass(frozen=True)
class MemoryEstimate:
    """Bytes a request needs, part by part (`parts`: (what, bytes) pairs)."""

    parts: tuple[tuple[str, int], ...] = ()

    @property
    def total(self) -> int:
        return sum(n for _, n in self.parts)

    def plus(self, what: str, nbytes: int) -> MemoryEstimate:
        return MemoryEstimate((*self.parts, (what, int(nbytes))))

    def times(self, factor: int, what: str) -> MemoryEstimate:
        """Every part `factor` times (a batch of `factor` evaluations side by side)."""
        return MemoryEstimate(tuple((f"{p} x {factor} {what}", n * factor) for p, n in self.parts))

    def describe(self) -> str:
        shown = ", ".join(f"{what} {format_bytes(n)}" for what, n in self.parts if n)
        return f"about {format_bytes(self.total)} ({shown})"


def format_bytes(nbytes: float) -> str:
    """1536 -> '1.5 KiB'; 3 * 2**30 -> '3.0 GiB'."""
    for unit in ("B", "KiB", "MiB", "GiB"):
        if abs(nbytes) < 1024:
            return f"{nbytes:.0f} B" if unit == "B" else f"{nbytes:.1f} {unit}"
        nbytes /= 1024
    return f"{nbytes:.1f} TiB"


def parse_memory(text) -> int:
    """'30G', '512M', '1.5GiB', '2e9' or a number of bytes -> bytes (binary units: G = 2**30)."""
    if isinstance(text, int | float) and not isinstance(text, bool):
        value = float(text)
    else:
        match = _MEMORY.fullmatch(str(text))
        if match is None:
            try:
                value = float(str(text))
            except ValueError:
                value = math.nan
        else:
            value = float(match.group(1)) * _UNITS[match.group(2).upper()]
    if not math.isfinite(value) or value <= 0:
        raise MemoryLimitError(
            f"max memory: expected a size such as 30G, 512M or a number of bytes, got {text!r}"
        )
    return int(value)


def _meminfo_available() -> int | None:
    try:
        with open("/proc/meminfo", encoding="ascii") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def _cgroup_limit() -> int | None:
    """The memory limit of this process's cgroup (v2), when one is set."""
    try:
        with open("/sys/fs/cgroup/memory.max", encoding="ascii") as limit:
            text = limit.read().strip()
        with open("/sys/fs/cgroup/memory.current", encoding="ascii") as current:
            used = int(current.read().strip())
    except (OSError, ValueError):
        return None
    return None if text == "max" else max(0, int(text) - used)


def available_memory() -> tuple[int, str]:
    """(bytes, where the number comes from): what this process may still allocate, the least
    of MemAvailable (/proc/meminfo), the cgroup's limit and the physical memory."""
    found: list[tuple[int, str]] = []
    available = _meminfo_available()
    if available is not None:
        found.append((available, "available (MemAvailable)"))
    limit = _cgroup_limit()
    if limit is not None:
        found.append((limit, "left under this container's limit"))
    try:
        physical = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        found.append((physical, "physical memory"))
    except (ValueError, OSError, AttributeError):
        pass
    if not found:
        return 2**62, "unknown"
    return min(found)


def tile_samples_of(graph: Graph, backend: str) -> int:
    """The tile size (samples) `backend` evaluates `graph` in by default."""
    if backend == "numpy":
        return NUMPY_TILE_SAMPLES
    if len(graph.nodes) >= JAX_LARGE_GRAPH[0]:
        return JAX_LARGE_GRAPH[1]
    if len(sums_of(graph).outputs) >= JAX_MANY_SUMS[0]:
        return JAX_MANY_SUMS[1]
    return JAX_TILE_SAMPLES


@lru_cache(maxsize=64)  # one walk per graph and tile: every render checks its estimate
def live_samples(graph: Graph, tile: tuple[int, ...]) -> int:
    """The most samples the values alive at once hold while the graph is run in order over
    one tile (values freed after their last use, outputs kept, as `run_graph(free_dead)`).

    A value varying over the axes A holds prod(tile[a] for a in A) samples: AXIS a varies over
    {a}, RANDOM and INPUT over every axis, a constant or parameter over none, any other node
    over the union of its sources'."""
    every = frozenset(range(len(tile)))
    varies: dict[int, frozenset[int]] = {}
    last_use: dict[int, int] = {}
    for i, node in enumerate(graph.nodes):
        for s in node.src:
            last_use[s.id] = i
    outputs = {o.id for o in graph.outputs}
    size: dict[int, int] = {}
    live = peak = 0
    for i, node in enumerate(graph.nodes):
        if node.op is Op.AXIS:
            axes = frozenset((node.arg,))
        elif node.op in (Op.RANDOM, Op.INPUT):
            axes = every
        else:
            axes = frozenset().union(*(varies[s.id] for s in node.src))
        varies[node.id] = axes
        size[node.id] = math.prod(tile[a] for a in axes)
        live += size[node.id]
        peak = max(peak, live)
        for sid in {s.id for s in node.src}:
            if last_use[sid] == i and sid not in outputs:
                live -= size[sid]
    return peak


def evaluation_estimate(
    graph: Graph,
    shape: tuple[int, ...],
    backend: str,
    *,
    itemsize: int = 4,
    batch: int = 1,
    tile_samples: int | None = None,
) -> MemoryEstimate:
    """What evaluating `graph` over `shape` samples (axis order) on `backend` holds at its
    peak, for `batch` parameter sets at once."""
    fields = len(output_roles(graph)[0])
    samples = math.prod(shape)
    tile = plan_tile_shape(tuple(shape), tile_samples or tile_samples_of(graph, backend))
    copies = FIELD_COPIES.get(backend, 1)
    estimate = MemoryEstimate(
        (
            (f"{fields} field output(s)", fields * samples * itemsize * copies),
            ("working set of one tile", live_samples(graph, tile) * itemsize),
        )
    )
    return estimate if batch == 1 else estimate.times(batch, "restarts")


def check_memory(estimate: MemoryEstimate, max_memory, what: str, advice: str = "") -> None:
    """Raise MemoryLimitError when `estimate` exceeds `max_memory` (bytes or '30G'; None: the
    memory this machine has available now). The message gives both numbers and the way out."""
    if max_memory is None:
        limit, source = available_memory()
        where = f"this machine has {format_bytes(limit)} {source}"
    else:
        limit = parse_memory(max_memory)
        where = f"the limit given is {format_bytes(limit)}"
    if estimate.total <= limit:
        return
    raise MemoryLimitError(
        f"{what} needs {estimate.describe()}, but {where}. "
        + (advice + " " if advice else "")
        + "To run it anyway, raise the limit (CLI: --max-memory 30G; API: max_memory='30G')."
    )
