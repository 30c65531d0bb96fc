"""In-between frames of a fitted rope sequence, and their export as GIF (or MP4).

The last step of §3.4.2 on top of `optimize.sequence`: instead of drawing frames between the
keyframes, interpolate the rope's control points. Between keyframes k and k + 1 the earlier
one is first moved to the later one's layout without changing its picture (the edit that
grew the rope: an appended segment starts degenerate, at the tail point; a subdivided
segment is split exactly, `rope_layout.apply_edit`), then every parameter (points, controls,
depths, colours, widths) is interpolated linearly. A rope that enters at keyframe k + 1 is
left out of the frames before it (it appears at its keyframe). `dirax animate` (and `dirax
export --gif`) call `write_gif`.

`export_sequence_glsl` writes the same animation as one shader driven by iTime: every keyframe
is moved to the last keyframe's layout (the edits after it, applied in order; each is linear
in the parameters, so interpolating there draws the same in-between frames as the GIF), and a
rope that enters later waits collapsed to a point outside the frame, jumping in at its
keyframe (`dx.export_glsl_animation`'s `jumps`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dirax.errors import DiraxError
from dirax.optimize import rope_layout
from dirax.optimize.space import resampled
from dirax.shaders.rope import MARGIN, make_rope, names


@dataclass(frozen=True)
class Frame:
    """One frame to render: the rope layout, its parameters, the ropes not drawn yet."""

    counts: tuple[int, ...]
    params: dict
    hidden: tuple[int, ...] = ()

    def program(self):
        program = make_rope(self.counts)
        return program.without([f"rope{r}" for r in self.hidden]) if self.hidden else program


def load_sequence(sequence) -> dict:
    """A sequence.json document from a fit-sequence folder, a path to the file, a dict or a
    `SequenceResult`."""
    if hasattr(sequence, "summary"):
        return sequence.summary()
    if isinstance(sequence, dict):
        return sequence
    path = Path(sequence)
    if path.is_dir():
        path = path / "sequence.json"
    if not path.is_file():
        raise DiraxError(
            f"{str(path)!r} does not exist; give the output folder of `dirax fit-sequence` "
            "(it holds sequence.json)"
        )
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as error:
        raise DiraxError(f"{path}: not a readable sequence.json ({error})") from None
    if not isinstance(doc, dict) or not doc.get("keyframes"):
        raise DiraxError(f"{path}: no keyframes in this sequence.json")
    return doc


def _keyframes(doc) -> list[tuple[tuple[int, ...], dict, dict]]:
    out = []
    for k, kf in enumerate(doc["keyframes"]):
        try:
            counts = tuple(int(n) for n in kf["segments"])
            params = {key: np.asarray(v, dtype=np.float64) for key, v in kf["params"].items()}
            edit = dict(kf["edit"])
        except (KeyError, TypeError, ValueError) as error:
            raise DiraxError(f"keyframe {k} of the sequence is malformed ({error})") from None
        out.append((counts, params, edit))
    return out


def _lerp(a: dict, b: dict, t: float) -> dict:
    return {k: (1.0 - t) * np.asarray(a[k]) + t * np.asarray(b[k]) for k in b}


def interpolate(sequence, frames_per_key: int = 8) -> list[Frame]:
    """The animation: each keyframe, then `frames_per_key - 1` frames towards the next one;
    the last keyframe ends it. Frames at keyframes hold exactly the keyframes' parameters."""
    if not isinstance(frames_per_key, int) or frames_per_key < 1:
        raise DiraxError(f"frames_per_key must be a positive integer, got {frames_per_key!r}")
    keys = _keyframes(load_sequence(sequence))
    frames = []
    for (counts, params, _), (next_counts, next_params, edit) in zip(keys, keys[1:], strict=False):
        frames.append(Frame(counts, params))
        if edit["kind"] == "new_rope":
            start, hidden = {**next_params, **params}, tuple(edit["ropes"])
        else:
            start, hidden = rope_layout.apply_edit(params, counts, edit)[0], ()
        for i in range(1, frames_per_key):
            t = i / frames_per_key
            frames.append(Frame(next_counts, _lerp(start, next_params, t), hidden))
    frames.append(Frame(keys[-1][0], keys[-1][1]))
    return frames


def render_frames(frames: list[Frame], size) -> list[np.ndarray]:
    """Each frame as an (H, W, 3) uint8 picture at `size`, 2x2 samples per pixel."""
    w, h = size
    out, cache = [], {}
    for frame in frames:
        key = (frame.counts, frame.hidden)
        if key not in cache:
            cache[key] = resampled(frame.program(), (2 * w, 2 * h))
        image = np.asarray(cache[key].render(2 * w, 2 * h, frame.params, backend="numpy"))
        image = image.reshape(h, 2, w, 2, 3).mean(axis=(1, 3))
        out.append(np.round(np.clip(image, 0.0, 1.0) * 255).astype(np.uint8))
    return out


def write_gif(sequence_dir, path, fps: float = 12.0, frames_per_key: int = 8, size=None) -> Path:
    """Render the interpolated animation of a fit-sequence folder into a looping GIF (or an
    MP4 when `path` ends in .mp4 and imageio-ffmpeg is installed); `size` defaults to the
    fit size. Pillow merges identical consecutive frames of a GIF into one. Returns the path
    written."""
    import imageio.v3 as iio

    doc = load_sequence(sequence_dir)
    if not fps > 0:
        raise DiraxError(f"fps must be > 0, got {fps!r}")
    size = tuple(size or doc.get("size") or (240, 240))
    pictures = render_frames(interpolate(doc, frames_per_key), size)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise DiraxError(
                "MP4 export needs imageio-ffmpeg (pip install imageio-ffmpeg); write a .gif"
            ) from None
        iio.imwrite(path, np.stack(pictures), fps=fps, macro_block_size=1)
        return path
    tmp = path.with_name(path.name + ".tmp.gif")
    iio.imwrite(tmp, np.stack(pictures), extension=".gif", duration=1000.0 / fps, loop=0)
    tmp.replace(path)
    return path


def final_layout(sequence) -> tuple[tuple[int, ...], list[dict], list[frozenset[str]]]:
    """(counts of the last keyframe, every keyframe's parameters in that layout, per pair of
    consecutive keyframes the names that jump instead of moving: the points of a rope that
    enters at the later one). Before its keyframe a rope has its entry colour, depths and
    width, and all its points at the corner (-MARGIN, -MARGIN), out of the frame."""
    keys = _keyframes(load_sequence(sequence))
    converted, waiting = [], []
    for j, (counts, params, _) in enumerate(keys):
        params, hidden = dict(params), set()
        for later_counts, later_params, edit in keys[j + 1 :]:
            if edit["kind"] == "new_rope":
                for r in edit["ropes"]:
                    kinds = names(r, later_counts[r])
                    entry = {k: later_params[k] for k in sum(kinds.values(), [])}
                    for k in kinds["points"] + kinds["controls"]:
                        entry[k] = np.full(2, -MARGIN)
                    params.update(entry)
                    hidden.add(r)
                counts = later_counts
            else:
                params, counts = rope_layout.apply_edit(params, counts, edit)
        converted.append(params)
        waiting.append(hidden)
    final_counts = keys[-1][0]
    jumps = []
    for before, after in zip(waiting, waiting[1:], strict=False):
        entering = before - after
        jumps.append(
            frozenset(
                k
                for r in entering
                for kind in ("points", "controls")
                for k in names(r, final_counts[r])[kind]
            )
        )
    return final_counts, converted, jumps


def export_sequence_glsl(
    sequence, flavour: str = "shadertoy", seconds_per_key: float = 1.0, hold: float = 1.0
) -> str:
    """A fit-sequence as one GLSL shader animated by iTime: keyframe k at k * seconds_per_key
    seconds, control points interpolated in between, the last keyframe held `hold` seconds,
    looping. The program is the rope of the last keyframe's layout, laid out as the fit."""
    from dirax.export import export_glsl_animation

    counts, keyframes, jumps = final_layout(sequence)
    if len(keyframes) < 2:
        raise DiraxError("the sequence has one keyframe: there is nothing to animate")
    return export_glsl_animation(
        make_rope(counts),
        keyframes,
        flavour,
        seconds_per_key=seconds_per_key,
        hold=hold,
        jumps=jumps,
    )
