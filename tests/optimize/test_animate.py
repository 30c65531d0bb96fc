"""In-between frames of a rope sequence: the interpolation hits the keyframes exactly and
moves the added segment out of the tail; a new rope appears at its keyframe; the GIF has one
frame per interpolated frame at the fit size; the `fit-sequence` and `animate` commands parse
and report; bad input fails cleanly. Sequences are written by hand (no fitting here)."""

from __future__ import annotations

import argparse
import io
import json

import numpy as np
import pytest
from PIL import Image

from dirax.cli.sequence import add_parser as add_sequence_parsers
from dirax.errors import DiraxError
from dirax.optimize import animate, rope_layout
from dirax.optimize.images import psnr
from dirax.optimize.sequence import SEQUENCE_FILE
from dirax.shaders.rope import depth_names, make_rope

BASE = make_rope(2).defaults | {"width": 7.0, "edge": 3.0, **dict.fromkeys(depth_names(2), 0.0)}
GROWN, _ = rope_layout.append(BASE, (2,), 0, (300.0, 120.0), (400.0, 200.0), 0.0, 0.0)
SPLIT, _ = rope_layout.subdivide_last(GROWN, (3,), 0)
SPLIT = SPLIT | {"rope0_p4": (250.0, 60.0)}


def keyframe(index, counts, params, edit):
    return {
        "index": index,
        "segments": list(counts),
        "edit": edit,
        "params": rope_layout.to_json(params),
    }


def write(folder, keyframes, size=(48, 48)):
    folder.mkdir(parents=True, exist_ok=True)
    doc = {"shader": "rope", "size": list(size), "keyframes": keyframes}
    (folder / SEQUENCE_FILE).write_text(json.dumps(doc))
    return folder


@pytest.fixture
def three(tmp_path):
    return write(
        tmp_path / "seq",
        [
            keyframe(0, (2,), BASE, {"kind": "first", "ropes": [0]}),
            keyframe(1, (3,), GROWN, {"kind": "append", "rope": 0}),
            keyframe(2, (4,), SPLIT, {"kind": "subdivide", "rope": 0}),
        ],
    )


def test_interpolation_starts_and_ends_at_the_keyframes(three):
    frames = animate.interpolate(three, frames_per_key=4)
    assert len(frames) == 2 * 4 + 1
    assert [f.counts for f in frames] == [(2,)] + [(3,)] * 4 + [(4,)] * 4
    for frame, params in ((frames[0], BASE), (frames[4], GROWN), (frames[8], SPLIT)):
        for name, value in params.items():
            np.testing.assert_allclose(frame.params[name], value, err_msg=name)
    # just after keyframe 0, the appended segment is a short piece out of the old tail
    tail, new = np.asarray(BASE["rope0_p2"]), np.asarray(frames[1].params["rope0_p3"])
    np.testing.assert_allclose(new, tail + (np.asarray(GROWN["rope0_p3"]) - tail) / 4)
    # the pictures move steadily towards the next keyframe
    pictures = [p / 255 for p in animate.render_frames(frames[4:], (64, 64))]
    closeness = [psnr(p, pictures[-1]) for p in pictures[:-1]]
    assert closeness == sorted(closeness)


def test_a_new_rope_appears_at_its_keyframe(tmp_path):
    two = make_rope((2, 2)).defaults | BASE
    folder = write(
        tmp_path / "ropes",
        [
            keyframe(0, (2,), BASE, {"kind": "first", "ropes": [0]}),
            keyframe(1, (2, 2), two, {"kind": "new_rope", "ropes": [1]}),
        ],
    )
    frames = animate.interpolate(folder, frames_per_key=3)
    assert [f.hidden for f in frames] == [(), (1,), (1,), ()]
    first, before = animate.render_frames([frames[0], frames[2]], (48, 48))
    np.testing.assert_array_equal(first, before)  # the same rope 0, rope 1 not drawn yet


def test_gif_has_every_frame_at_the_fit_size(three, tmp_path):
    path = animate.write_gif(three, tmp_path / "out" / "knot.gif", fps=10, frames_per_key=3)
    with Image.open(path) as gif:
        assert gif.size == (48, 48)
        assert gif.n_frames == 2 * 3 + 1
        assert gif.info["duration"] == 100 and gif.info["loop"] == 0
    bigger = animate.write_gif(three, tmp_path / "big.gif", frames_per_key=2, size=(80, 60))
    with Image.open(bigger) as gif:
        assert gif.size == (80, 60) and gif.n_frames == 5


def run(argv):
    parser = argparse.ArgumentParser(prog="dirax")
    add_sequence_parsers(parser.add_subparsers(dest="command"))
    args = parser.parse_args(argv)
    out = io.StringIO()
    return args.run(args, out), out.getvalue()


def test_animate_command(three, tmp_path):
    target = tmp_path / "a.gif"
    status, text = run(["animate", str(three), "--gif", "-o", str(target), "--frames-per-key", "2"])
    assert status == 0 and f"wrote {target}" in text
    with Image.open(target) as gif:
        assert gif.n_frames == 5
    with pytest.raises(DiraxError, match="--gif writes a .gif"):
        run(["animate", str(three), "--gif", "-o", str(tmp_path / "a.png")])
    with pytest.raises(DiraxError, match="say what to write"):
        run(["animate", str(three)])
    with pytest.raises(DiraxError, match="fit-sequence grows a rope"):
        run(["fit-sequence", "circle", "--targets", str(tmp_path)])


def test_bad_sequences_fail_cleanly(tmp_path, three):
    with pytest.raises(DiraxError, match="sequence.json"):
        animate.interpolate(tmp_path / "missing")
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / SEQUENCE_FILE).write_text("{not json")
    with pytest.raises(DiraxError, match="not a readable"):
        animate.interpolate(broken)
    (broken / SEQUENCE_FILE).write_text(json.dumps({"keyframes": [{"segments": [2]}]}))
    with pytest.raises(DiraxError, match="keyframe 0 .* malformed"):
        animate.interpolate(broken)
    with pytest.raises(DiraxError, match="frames_per_key"):
        animate.interpolate(three, frames_per_key=0)
    with pytest.raises(DiraxError, match="fps"):
        animate.write_gif(three, tmp_path / "x.gif", fps=0)
