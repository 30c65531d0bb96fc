"""`dirax trace info`: the channel count after each reduction, and the kept channels."""

from __future__ import annotations

from dirax.compile import PASSES
from tests.cli.running import run


def test_trace_info_lists_each_reduction(capsys):
    out, _ = run(capsys, "trace", "info", "circle")
    lines = out.splitlines()
    assert lines[0].split() == ["program", "circle"]
    labels = ["without constants", "without built-in internals", "offsets and scalings"]
    assert all(any(label in line for line in lines) for label in labels)
    counts = [int(line.split()[-1]) for line in lines if line.startswith("  ")]
    assert counts == sorted(counts, reverse=True) and counts[-1] >= 4
    assert f"channels     {counts[-1]} (3 outputs" in out and "fingerprint" in out


def test_trace_info_channels_and_target(capsys):
    out, _ = run(capsys, "trace", "info", "tf_raymarch", "--target", "40", "--channels")
    assert "last iteration of iterative-improvement loops" in out
    channel_lines = [line for line in out.splitlines() if line.startswith("  c")]
    assert 30 <= len(channel_lines) <= 50
    assert "output" in channel_lines[0] and "tf_raymarch.py:" in out


def test_dump_after_trace_features(capsys):
    assert "trace_features" in PASSES and "trace" in PASSES
    out, _ = run(capsys, "info", "circle", "--dump-after", "trace_features")
    assert "--- IR after trace_features ---" in out and "out c0 %" in out
