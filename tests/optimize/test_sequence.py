"""`fit_sequence` on two keyframes drawn by the rope shader itself: the second grows by an
appended segment and starts from the first one's result, the fits come close, the depth pass
changes depths only; the layout edits (subdivide, append, pass depths back) keep pictures; the
append-or-subdivide decision on constructed cases; reading ropes off a target; and bad input.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from dirax.cli.main import main
from dirax.errors import DiraxError
from dirax.optimize import rope_init, rope_layout, sequence
from dirax.optimize.images import psnr, save_png
from dirax.shaders.rope import depth_names, make_rope

SIZE = (64, 64)
BASE = {
    "width": 7.0,
    "edge": 3.0,
    "edge_color": (0.1, 0.08, 0.06),
    "rope0_color": (0.86, 0.55, 0.22),
    "rope0_p0": (60.0, 300.0),
    "rope0_c0": (140.0, 300.0),
    "rope0_p1": (220.0, 290.0),
    "rope0_c1": (290.0, 280.0),
    "rope0_p2": (340.0, 240.0),
    **dict.fromkeys(depth_names(2), 0.0),
}
# the second keyframe: one more segment at the tail, up and back to the left
GROWN, GROWN_COUNTS = rope_layout.append(BASE, (2,), 0, (280.0, 130.0), (390.0, 170.0), 0.0, 0.0)


def picture(counts, params, size=SIZE):
    return rope_init.render(counts, params, size, supersample=4)


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    out = tmp_path_factory.mktemp("seq")
    targets = [picture((2,), BASE), picture(GROWN_COUNTS, GROWN)]
    result = sequence.fit_sequence(
        targets,
        out=out,
        restarts=2,
        iters=80,
        first_segments=2,
        candidates=16,
        progress=False,
    )
    return result, out, targets


@pytest.mark.slow
def test_recovers_both_keyframes_and_writes_every_file(fitted):
    result, out, targets = fitted
    assert [kf.counts for kf in result.keyframes] == [(2,), (3,)]
    assert [kf.edit["kind"] for kf in result.keyframes] == ["first", "append"]
    for kf, target in zip(result.keyframes, targets, strict=True):
        assert kf.psnr > 24.0, kf.index
        assert psnr(picture(kf.counts, kf.params), target) == pytest.approx(kf.psnr, abs=0.5)
        folder = out / f"keyframe_{kf.index:02d}"
        for name in ("params.json", "result.png", "compare.png"):
            assert (folder / name).stat().st_size > 0, name
        assert set(json.loads((folder / "params.json").read_text())) == set(kf.params)
    tail = np.asarray(result.keyframes[1].params["rope0_p3"])
    assert np.linalg.norm(tail - GROWN["rope0_p3"]) < 25.0  # the new end found (layout px)
    doc = json.loads((out / "sequence.json").read_text())
    assert [k["segments"] for k in doc["keyframes"]] == [[2], [3]]
    assert doc["keyframes"][1]["lineage"] == [[0, 1, 2, 3]]
    assert (out / "strip.png").is_file()


@pytest.mark.slow
def test_second_keyframe_starts_from_the_first_result(fitted):
    result, _, _ = fitted
    first, second = result.keyframes
    for name in ("rope0_p0", "rope0_c0", "rope0_p1", "rope0_c1", "rope0_p2", "width"):
        np.testing.assert_allclose(second.init[name], first.params[name], err_msg=name)
    assert "rope0_p3" in second.init and "rope0_p3" not in first.init
    for name in ("width", "edge", "edge_color", "rope0_color"):  # the look is held
        np.testing.assert_array_equal(second.params[name], first.params[name], err_msg=name)


@pytest.mark.slow
def test_depth_pass_changes_only_depths(monkeypatch):
    """Segment 2 crosses segment 0; the target has it on top, the keyframe below."""
    crossing = BASE | {
        "rope0_p0": (60.0, 240.0), "rope0_c0": (160.0, 240.0), "rope0_p1": (260.0, 240.0),
        "rope0_c1": (380.0, 180.0), "rope0_p2": (220.0, 100.0), "rope0_c2": (150.0, 200.0),
        "rope0_p3": (160.0, 420.0), **dict.fromkeys(depth_names(3), 0.0),
    }  # fmt: skip
    over = crossing | {"rope0_z2": 1.0, "rope0_zc2": 1.0, "rope0_z3": 1.0}
    under = crossing | {"rope0_z2": -1.0, "rope0_zc2": -1.0, "rope0_z3": -1.0}
    size = (96, 96)
    target, wrong = picture((3,), over, size), picture((3,), under, size)
    keyframe = sequence.Keyframe(
        0, "<array>", (3,), {"kind": "first"}, rope_layout.to_json(under), [[0, 1, 2, 3]],
        rope_init.mse(wrong, target), 0.0, target, wrong, wrong,
    )  # fmt: skip
    calls = []
    real_fit = sequence.fit

    def spy(program, *args, **kwargs):
        calls.append(program)
        return real_fit(program, *args, **kwargs)

    monkeypatch.setattr(sequence, "fit", spy)
    record = sequence._depth_pass(
        keyframe, size, 4, 40, 0, np.random.default_rng(0), {"progress": False}, lambda m: None
    )
    assert [p.name for p in calls[0].params] == depth_names((3,))
    assert record["kept"] and record["mse_after"] < record["mse_before"] / 4
    changed = {k for k in under if not np.allclose(keyframe.params[k], under[k])}
    assert changed and changed <= set(depth_names((3,)))
    assert psnr(picture((3,), keyframe.params, size), target) > 30.0


def test_only_freezes_everything_but_the_free_parameters():
    program = make_rope(2)
    view = sequence.only(program, BASE, ["rope0_z1"])
    assert [p.name for p in view.params] == ["rope0_z1"]
    np.testing.assert_allclose(
        view.render(120, 120, backend="numpy"), program.render(120, 120, BASE, backend="numpy")
    )


def test_subdivide_and_degenerate_append_keep_the_picture():
    base = picture((2,), BASE)
    split, counts = rope_layout.subdivide_last(BASE, (2,), 0)
    assert counts == (3,)
    assert psnr(picture(counts, split), base) > 40.0
    grown, counts = rope_layout.append(BASE, (2,), 0)
    np.testing.assert_allclose(picture(counts, grown), base, atol=1e-5)
    assert rope_layout.grow_lineage([0.0, 1.0, 2.0], "subdivide") == [0.0, 1.0, 1.5, 2.0]
    assert rope_layout.grow_lineage([0.0, 1.0], "append") == [0.0, 1.0, 2.0]


def test_pass_depths_follows_the_rope_through_a_subdivision():
    final, counts = rope_layout.subdivide_last(BASE, (2,), 0)
    final = final | {"rope0_z0": 0.2, "rope0_zc0": 0.4, "rope0_z1": 0.6}
    final |= {"rope0_zc1": 0.5, "rope0_z2": 0.3, "rope0_zc2": 0.1, "rope0_z3": -0.2}
    lineage = [[0.0, 1.0, 1.5, 2.0]]
    back = rope_layout.pass_depths(final, counts, lineage, BASE, (2,), [[0.0, 1.0, 2.0]])
    assert back["rope0_z0"] == pytest.approx(0.2) and back["rope0_z2"] == pytest.approx(-0.2)
    assert back["rope0_zc0"] == pytest.approx(0.4)
    # the undivided last segment meets the final depth at its middle (u = 1.5)
    mid = rope_layout._bezier(back["rope0_z1"], back["rope0_zc1"], back["rope0_z2"], 0.5)
    assert mid == pytest.approx(0.3)


def test_grow_appends_when_the_target_has_more_rope_and_subdivides_otherwise():
    rng = np.random.default_rng(0)
    longer = picture(GROWN_COUNTS, GROWN)
    edit, counts, inits, decision = rope_init.grow(BASE, (2,), longer, SIZE, rng, 24, 3)
    assert edit == {"kind": "append", "rope": 0} and counts == (3,)
    assert decision["best_append_mse"] < decision["not_adding_mse"] and len(inits) == 3
    same = picture((2,), BASE)  # nothing new to explain: any added segment only costs
    edit, counts, inits, decision = rope_init.grow(BASE, (2,), same, SIZE, rng, 24, 3)
    assert edit == {"kind": "subdivide", "rope": 0} and counts == (3,)
    assert psnr(picture(counts, inits[0]), same) > 40.0


def test_reading_ropes_off_a_target():
    two = make_rope((2, 2)).defaults | {
        "rope1_p0": (60.0, 380.0), "rope1_c0": (150.0, 380.0), "rope1_p1": (240.0, 380.0),
        "rope1_c1": (330.0, 380.0), "rope1_p2": (420.0, 380.0), "rope0_p0": (60.0, 120.0),
        "rope0_c0": (150.0, 120.0), "rope0_p1": (240.0, 120.0), "rope0_c1": (330.0, 120.0),
        "rope0_p2": (420.0, 120.0), "width": 7.0, "edge": 2.5,
    }  # fmt: skip
    target = picture((2, 2), two, (160, 160))
    colours = rope_init.fill_colors(target)
    assert len(colours) == 2
    for want in (two["rope0_color"], two["rope1_color"]):
        assert min(np.max(np.abs(c - want)) for c in colours) < 0.05
    assert not rope_init.is_new_color(two["rope1_color"], colours)
    w, e, _ = rope_init.stroke_widths(target)
    assert w == pytest.approx(49.0, rel=0.15) and e == pytest.approx(6.25, rel=0.3)
    rope = rope_init.initial_rope(target, 0, 2, two["rope1_color"], (w, e))
    ends = sorted([rope["rope0_p0"][0], rope["rope0_p2"][0]])
    assert ends[0] == pytest.approx(60.0, abs=15) and ends[1] == pytest.approx(420.0, abs=15)
    assert abs(rope["rope0_p1"][1] - 380.0) < 6.0


def test_bad_input_says_what_is_wrong(tmp_path):
    with pytest.raises(DiraxError, match="does not exist"):
        sequence.fit_sequence(tmp_path / "nowhere", out=tmp_path / "o")
    (tmp_path / "empty").mkdir()
    with pytest.raises(DiraxError, match="no keyframe images"):
        sequence.fit_sequence(tmp_path / "empty", out=tmp_path / "o")
    notes = tmp_path / "notes"
    notes.mkdir()
    (notes / "readme.txt").write_text("not a picture")
    with pytest.raises(DiraxError, match="readme.txt"):
        sequence.fit_sequence(notes, out=tmp_path / "o")
    fake = tmp_path / "fake"
    fake.mkdir()
    (fake / "frame_00.png").write_text("not a PNG either")
    with pytest.raises(DiraxError, match="not an image"):
        sequence.fit_sequence(fake, out=tmp_path / "o")
    mixed = tmp_path / "mixed"
    mixed.mkdir()
    save_png(mixed / "a.png", np.ones((32, 32, 3)))
    save_png(mixed / "b.png", np.ones((32, 48, 3)))
    with pytest.raises(DiraxError, match="differ in size"):
        sequence.fit_sequence(mixed, out=tmp_path / "o")
    blank = tmp_path / "blank"
    blank.mkdir()
    save_png(blank / "a.png", np.ones((32, 32, 3)))
    with pytest.raises(DiraxError, match="no rope"):
        sequence.fit_sequence(blank, out=tmp_path / "o")
    assert main(["fit-sequence", "circle", "--targets", str(blank)]) == 2


def test_a_new_colour_brings_a_new_rope():
    two = make_rope((2, 2)).defaults | BASE | {
        "rope1_p0": (60.0, 120.0), "rope1_c0": (150.0, 110.0), "rope1_p1": (240.0, 120.0),
        "rope1_c1": (330.0, 130.0), "rope1_p2": (420.0, 120.0), "rope1_color": (0.25, 0.45, 0.8),
    }  # fmt: skip
    target = picture((2, 2), two, (120, 120))
    first = sequence._next_layout(0, "a", picture((2,), BASE, (120, 120)), {}, (), [], 2)
    edit, params, counts, lineage = first
    assert edit == {"kind": "first", "ropes": [0]} and counts == (2,)
    assert sequence._next_layout(1, "b", picture((2,), BASE, (120, 120)), *first[1:], 2) is None
    edit, params, counts, lineage = sequence._next_layout(
        1, "c", target, params, counts, lineage, 2
    )
    assert edit == {"kind": "new_rope", "ropes": [1]} and counts == (2, 2)
    assert lineage == [[0, 1, 2], [0, 1, 2]]
    np.testing.assert_allclose(params["rope1_color"], two["rope1_color"], atol=0.05)
    assert abs(params["rope1_p1"][1] - 120.0) < 8.0
