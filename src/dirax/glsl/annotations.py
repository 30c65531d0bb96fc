"""What the comments of a GLSL file declare: parameter ranges and the layout size.

Part of `dirax.glsl` (the importer). A global becomes a parameter when it is a `uniform`, when
its line ends in `// dirax: param LO HI [DEFAULT]`, or when the caller names it; `dirax
export`'s own comments (`// NAME, range [lo, hi]`, `// NAME = v, range [lo, hi]`) are read
too, so an exported shader imports with its parameters' names, values and ranges. The layout
size comes from `// dirax: size W H` or the export's `// layout: WxH pixels`.
"""

from __future__ import annotations

import ast
import math
import re
from dataclasses import dataclass

_DIRAX = re.compile(r"//\s*dirax:\s*param\b(?P<rest>.*)$")
_EXPORT = re.compile(
    r"//\s*(?P<name>[^\s=,]+)(?:\s*=\s*(?P<value>\([^)]*\)|[^,]+))?,\s*range\s*\[(?P<range>.*)\]"
)
_SIZE = (
    re.compile(r"//\s*dirax:\s*size\s+(\d+)\s*[x ]\s*(\d+)"),
    re.compile(r"//\s*layout:\s*(\d+)x(\d+)\s+pixels"),
)


@dataclass(frozen=True)
class Annotation:
    """A parameter declared by a comment: its range, maybe its default, maybe its name."""

    lo: float | tuple[float, ...] | None
    hi: float | tuple[float, ...] | None
    default: float | tuple[float, ...] | None = None
    name: str | None = None


def _numbers(text: str):
    """'0, 1' or '(0, 0), (1, 1)' -> a list of floats / tuples (inf spelt as in Python)."""
    text = re.sub(r"(?<![\w.])inf\b", "1e999", text)
    value = ast.literal_eval("[" + text + "]")
    return [tuple(float(v) for v in x) if isinstance(x, tuple) else float(x) for x in value]


def annotation(comment: str) -> Annotation | None:
    """The parameter a trailing comment declares, or None. Raises ValueError when it is a
    `dirax:` annotation that does not read."""
    match = _DIRAX.search(comment)
    if match:
        words = match.group("rest").split()
        if len(words) not in (2, 3):
            raise ValueError("write `// dirax: param LO HI` or `// dirax: param LO HI DEFAULT`")
        values = [float(w) for w in words]
        if not all(math.isfinite(v) for v in values):
            raise ValueError("a parameter's range and default must be finite numbers")
        default = values[2] if len(values) == 3 else None
        return Annotation(values[0], values[1], default)
    match = _EXPORT.search(comment)
    if match:
        try:
            bounds = _numbers(match.group("range"))
            value = _numbers(match.group("value").strip()) if match.group("value") else [None]
        except (ValueError, SyntaxError):
            return None
        if len(bounds) != 2:
            return None
        name = match.group("name")
        return Annotation(bounds[0], bounds[1], value[0], name if name.isidentifier() else None)
    return None


def layout_size(comments: list[str]) -> tuple[int, int] | None:
    for comment in comments:
        for pattern in _SIZE:
            match = pattern.search(comment)
            if match:
                return int(match.group(1)), int(match.group(2))
    return None
