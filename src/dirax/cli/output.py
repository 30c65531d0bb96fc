"""What the command modules share on the output side: one-line summaries and written files.

Part of the command line (`dirax.cli`), beside `dirax.cli.args`: command modules import it,
it imports no command module. A path the user gives with -o is checked before the (possibly
slow) work starts, and a failed write is a DiraxError naming the path, so `dirax.cli.main`
prints it as `dirax: error: ...` with exit status 2.
"""

from __future__ import annotations

import re
from pathlib import Path

from dirax.errors import DiraxError


def first_line(doc: str | None) -> str:
    """The docstring's first sentence (lines of its first paragraph joined, up to a full stop
    before a capital), cut at a word near 110 characters."""
    paragraph = " ".join((doc or "").strip().split("\n\n")[0].split())
    if not paragraph:
        return "(no description)"
    end = re.search(r"\.\s+(?=[A-Z])", paragraph)
    sentence = paragraph if end is None else paragraph[: end.start() + 1]
    if len(sentence) <= 110:
        return sentence
    return sentence[:110].rsplit(" ", 1)[0].rstrip(",;:") + " ..."


def param_count(program) -> str:
    """'4 params (6 values)': declared parameters, and their components when vectors add more."""
    values = sum(p.size for p in program.params)
    declared = len(program.params)
    if values == declared:
        return f"{declared} params"
    return f"{declared} params ({values} values)"


def check_output_folder(path: Path) -> None:
    """Refuse an -o path whose folder does not exist, before anything is computed."""
    folder = path.parent
    if not folder.is_dir():
        raise DiraxError(
            f"cannot write {str(path)!r}: the folder {str(folder)!r} does not exist; "
            f"create it first (mkdir -p {folder}) or pick another -o path"
        )


def png_output_path(text: str | None, program) -> Path:
    """The PNG that `dirax render` / `grad-map` writes: -o, else NAME.png here."""
    path = Path(text) if text else Path(f"{program.name}.png")
    if path.suffix.lower() != ".png":
        raise DiraxError(
            f"-o: dirax render writes PNG images; give a path ending in .png, got {text!r}"
        )
    check_output_folder(path)
    return path


def save_png(picture, path: Path) -> None:
    """Write a Pillow image as PNG; an OSError becomes a DiraxError naming the path."""
    try:
        picture.save(path, format="PNG")
    except OSError as error:
        raise DiraxError(f"cannot write {str(path)!r}: {error}") from None


def write_text(path: Path, text: str) -> None:
    """Write a text file; an OSError becomes a DiraxError naming the path."""
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as error:
        raise DiraxError(f"cannot write {str(path)!r}: {error}") from None


__all__ = [
    "check_output_folder",
    "first_line",
    "param_count",
    "png_output_path",
    "save_png",
    "write_text",
]
