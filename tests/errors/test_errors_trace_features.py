"""Bad input to program traces (`dx.trace`, the whitening, `dirax trace info`): a program with
no intermediate values, a trace too large for memory at the requested size, a whitening file
that does not match the trace layout. Clear messages; nothing the user had is lost."""

from __future__ import annotations

import numpy as np
import pytest

import dirax as dx
from dirax.cli.main import main
from dirax.learn.whiten import fit_whitening, load_whitening
from dirax.transforms.trace import TraceFeaturesError, TraceLayoutError


@dx.program()
def passthrough(x, y, p):
    return dx.vec3(x, y, 0.5)  # nothing computed: the outputs are the coordinates


@dx.program(params={"k": dx.param(0.3, lo=0, hi=1)})
def wavy(x, y, p):
    a = dx.sin(x * p.k)
    b = dx.cos(y * a)
    return dx.vec3(a * b, a + b, dx.sqrt(a * a + b * b))


@dx.program()
def other(x, y, p):
    u = dx.exp(-x * y * 0.01)
    return dx.vec3(u, dx.sin(u), dx.cos(u))


def test_program_with_no_intermediate_values():
    with pytest.raises(TraceFeaturesError) as info:
        dx.trace(passthrough)
    message = str(info.value)
    assert "'passthrough'" in message and "no intermediate values" in message


def test_not_a_program():
    with pytest.raises(TraceFeaturesError, match="takes a dirax program"):
        dx.trace(lambda x, y: x)


def test_trace_too_large_for_memory_says_how_to_reduce():
    tr = dx.trace(wavy)
    with pytest.raises(TraceFeaturesError) as info:
        tr.render(20000, 20000, max_bytes=2**30)
    message = str(info.value)
    assert "20000x20000" in message and "MiB" in message
    assert "smaller size" in message and "target=" in message and "render_blocks" in message


def test_one_row_over_the_budget():
    tr = dx.trace(wavy)
    with pytest.raises(TraceFeaturesError, match="smaller width"):
        next(tr.render_blocks(64, 4, max_bytes=100))


def test_large_trace_is_rendered_in_blocks_under_the_budget():
    tr = dx.trace(wavy)
    budget = tr.row_bytes(40) * 4  # four rows per block
    whole = tr.render(40, 30, whiten=False)
    blocks = list(tr.render_blocks(40, 30, whiten=False, max_bytes=budget))
    assert len(blocks) == 8 and all(b.nbytes <= budget for _, b in blocks)
    assert np.array_equal(np.concatenate([b for _, b in blocks]), whole)


def test_whitening_of_another_layout_is_refused(tmp_path):
    mine, theirs = dx.trace(wavy), dx.trace(other)
    path = tmp_path / "theirs.npz"
    fit_whitening(theirs.render(8, 8, whiten=False), theirs.fingerprint).save(path)
    with pytest.raises(TraceLayoutError) as info:
        mine.load_whitening(path)
    message = str(info.value)
    assert theirs.fingerprint in message and mine.fingerprint in message
    assert "fit a new one" in message
    with pytest.raises(TraceLayoutError):
        dx.trace(wavy, whitening=str(path))
    with pytest.raises(TraceLayoutError):
        load_whitening(path, mine.fingerprint)


def test_a_refused_whitening_keeps_the_one_in_use(tmp_path):
    tr, theirs = dx.trace(wavy), dx.trace(other)
    mine = tr.fit_whitening([tr.render(8, 8, whiten=False)])
    path = tmp_path / "theirs.npz"
    fit_whitening(theirs.render(8, 8, whiten=False), theirs.fingerprint).save(path)
    with pytest.raises(TraceLayoutError):
        tr.load_whitening(path)
    assert tr.whitening is mine
    assert path.exists()


def test_whitening_with_another_channel_count():
    w = fit_whitening(np.zeros((10, 4)) + np.arange(4), "fp")
    with pytest.raises(TraceLayoutError, match="4 channels but the trace has 5"):
        w.apply(np.zeros((2, 5)))
    with pytest.raises(TraceLayoutError, match="fitted for trace layout fp"):
        w.apply(np.zeros((2, 4)), fingerprint="another")


def test_not_a_whitening_file(tmp_path):
    path = tmp_path / "junk.npz"
    path.write_bytes(b"not an npz")
    with pytest.raises(TraceLayoutError, match="not a whitening file"):
        load_whitening(path)
    with pytest.raises(TraceLayoutError, match="not a whitening file"):
        load_whitening(tmp_path / "missing.npz")


def test_whiten_without_a_whitening():
    tr = dx.trace(wavy)
    with pytest.raises(TraceFeaturesError, match="no whitening yet"):
        tr.render(4, 4, whiten=True)


def test_fit_whitening_on_renders_of_another_trace():
    tr = dx.trace(wavy)
    with pytest.raises(TraceLayoutError, match="raw renders of this trace"):
        tr.fit_whitening([np.zeros((4, 4, len(tr) + 1))])
    assert tr.whitening is None


def test_cli_trace_info_of_a_program_without_intermediates(capsys, tmp_path):
    source = tmp_path / "flat.py"
    source.write_text(
        "import dirax as dx\n\n@dx.program()\ndef flat(x, y, p):\n    return dx.vec3(x, y, 0.5)\n"
    )
    code = main(["trace", "info", f"{source}:flat"])
    _, err = capsys.readouterr()
    assert code == 2 and err.startswith("dirax: error: ") and "no intermediate values" in err
    assert "Traceback" not in err


def test_cli_trace_info_bad_target(capsys):
    code = main(["trace", "info", "circle", "--target", "none"])
    _, err = capsys.readouterr()
    assert code == 2 and "--target takes a positive channel count or 'all'" in err
