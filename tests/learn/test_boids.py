"""The boids application (ch. 6 §6.5.5.1): the dirax step against its NumPy reference, the
trace's channels, permutation equivariance of the data, and `dirax learn boids` end to end
on a tiny run with its bad inputs."""

from __future__ import annotations

import json

import numpy as np
import pytest

import dirax as dx
from dirax.cli.main import main
from dirax.compile import compile_graph
from dirax.learn import checkpoint
from dirax.learn.boids import (
    BOIDS,
    boids_step,
    evaluate_flocks,
    fine_rollout,
    initial_states,
    numpy_step,
    permute,
)
from dirax.learn.boids_data import FlockData

TINY = ["--steps", "3", "--batch", "4", "--train-flocks", "2", "--rollout", "90"]
TINY += ["--burn-in", "10", "--eval-steps", "16,20,64", "--test-examples", "4"]
TINY += ["--pool", "8", "--refresh", "4", "--eval-every", "1"]


@pytest.fixture(scope="module")
def flocks():
    """Two flocks after 120 fine steps (formed, moving, some boids close to others)."""
    return fine_rollout(initial_states(2, np.random.default_rng(3)), 120)[:, -1]


@pytest.fixture(scope="module")
def traced():
    return dx.trace(boids_step, target=None)


@pytest.mark.parametrize("m", [1.0, 40.0])
def test_dirax_step_equals_the_numpy_reference(flocks, m):
    got = evaluate_flocks(compile_graph(boids_step), flocks, m)
    want = numpy_step(flocks, m)
    assert got.shape == (2, BOIDS, 4)
    assert np.max(np.abs(got - want)) < 1e-3  # float32 program, float64 reference
    # the state does change: some boid interacts (else the check above would be weak)
    assert np.max(np.abs(want[..., 2:] - flocks[..., 2:])) > 1.0


def test_trace_logs_every_value_of_the_coarse_step(traced, flocks):
    # 4 outputs, then per boid ~35 values for each of the 40 others and its own state
    assert len(traced) == 1405
    assert [c.role for c in traced.channels[:4]] == ["output"] * 4
    assert {c.role for c in traced.channels[4:]} == {"intermediate"}
    trace = evaluate_flocks(traced.graph(), flocks, 20.0)
    assert trace.shape == (2, BOIDS, 1405)
    np.testing.assert_allclose(trace[..., :4], numpy_step(flocks, 20.0), atol=1e-3)
    # the trace differs between boids (it is per-boid, not the flock's global state only)
    assert np.mean(np.std(trace, axis=1) > 0) > 0.5


def test_pick_reads_a_vector_at_a_traced_index():
    @dx.program(params={"v": dx.param((3.0, 5.0, 7.0, 11.0, 13.0))}, axes=("x", "y"))
    def picker(x, y, p):
        return dx.pick(p.v, dx.floor(x))

    row = picker.render(7, 1, backend="numpy")[0]
    np.testing.assert_array_equal(
        row, [3.0, 5.0, 7.0, 11.0, 13.0, 13.0, 13.0]
    )  # past the end: last


def test_pick_logs_only_its_result(traced):
    # dx.pick's chain of 39 selects is a built-in: of each of the 4 calls (x, y, vx, vy of
    # the boid) only the result is a channel
    picks = [c for c in traced.channels if c.op == "select" and "dx.pick(" in c.where]
    assert len(picks) == 4


def test_permuting_the_boids_permutes_the_step(flocks):
    order = np.random.default_rng(5).permutation(BOIDS)
    permuted = flocks[:, order]
    for step in (numpy_step, lambda s, m: evaluate_flocks(compile_graph(boids_step), s, m)):
        np.testing.assert_allclose(step(permuted, 30.0), step(flocks, 30.0)[:, order], atol=1e-3)


def test_augmented_examples_keep_start_and_truth_matched(traced):
    data = FlockData(traced, {"train": 2}, rollout=60, burn_in=0, seed=1)
    rng = np.random.default_rng(2)
    examples = data.draw("train", np.array([20, 25, 30]), rng, shuffle=True)
    for start, m, truth in zip(examples.start, examples.m, examples.truth, strict=True):
        # m fine steps from the permuted start are the permuted ground truth
        np.testing.assert_allclose(fine_rollout(start[None], int(m))[0, -1], truth, atol=2e-2)
    rollout = data.rollouts["train"]
    assert not any(np.array_equal(s, rollout[f, t]) for s in examples.start for f in (0, 1)
                   for t in range(61))  # fmt: skip
    shuffled = permute(rollout[:, :1], np.random.default_rng(0))
    assert sorted(map(tuple, shuffled[0, 0])) == sorted(map(tuple, rollout[0, 0]))


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("learn") / "boids"
    return main(["learn", "boids", *TINY, "--out", str(out)]), out


def test_cli_writes_the_summary_with_errors_per_m(run, capsys):
    status, out = run
    assert status == 0
    for name in ("summary.json", "curves.png", "checkpoint.npz", "whitening.npz"):
        assert (out / name).is_file(), name
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary["errors"]) == ["16", "20", "64"]
    for row in summary["errors"].values():
        assert all(np.isfinite(row[k]) and row[k] >= 0 for k in ("ours", "io", "naive"))
    assert summary["ours"]["inputs"] == 1405 and summary["io"]["inputs"] == 8
    # equal weights: I/O's K matched to the trace model within one unit of K (8 + 48)
    assert abs(summary["ours"]["weights"] - summary["io"]["weights"]) <= 56
    assert summary["io"]["k"] == round(48 * (1405 + 48) / (8 + 48))


def test_cli_resume_continues_and_refuses_other_settings(run, capsys):
    out = run[1]
    assert main(["learn", "boids", *TINY[:1], "5", *TINY[2:], "--out", str(out), "--resume"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["run"]["steps"] == 5
    capsys.readouterr()
    changed = [a if a != "90" else "100" for a in TINY]
    assert main(["learn", "boids", *changed, "--out", str(out), "--resume"]) == 2
    assert "rollout" in capsys.readouterr().err


def test_resume_of_another_programs_run_is_refused(tmp_path, capsys):
    meta = {"program": "mandelbrot", "program_fingerprint": "0" * 16, "layout_fingerprint": "x"}
    checkpoint.save(tmp_path, meta, {})
    before = (tmp_path / checkpoint.CHECKPOINT).read_bytes()
    assert main(["learn", "boids", *TINY, "--out", str(tmp_path), "--resume"]) == 2
    err = capsys.readouterr().err
    assert "dirax: error:" in err and "mandelbrot" in err
    assert (tmp_path / checkpoint.CHECKPOINT).read_bytes() == before  # nothing lost


@pytest.mark.parametrize(
    "change, message",
    [
        (["--rollout", "50"], "--rollout 50"),
        (["--batch", "0"], "--batch must be at least 1"),
        (["--m-lo", "30", "--m-hi", "20"], "--m-hi"),
        (["--pool", "2"], "--pool"),
    ],
)
def test_bad_sizes_are_refused_before_any_work(tmp_path, capsys, change, message):
    out = tmp_path / "never"
    assert main(["learn", "boids", *TINY, *change, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "dirax: error:" in err and message in err
    assert not out.exists()
