"""`dirax synth-compare` / `dx.audio.compare` end to end, tiny, on the toy program file of
tests/audio/toy.py (the FM synth's compile takes minutes; the code path is the same): the
files, the summary's keys, the equal-time budget, and bad input (unknown method, tanh for a
program file, a silent target, an occupied folder, a bad budget factor)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import soundfile

from dirax.audio.compare import METHODS, parse_methods
from dirax.cli.main import main
from dirax.errors import AudioError
from tests.audio import toy

TOY = f"{Path(toy.__file__).resolve()}:square_tone"
RUN = ["--restarts", "2", "--iters", "4", "--population", "6", "--quiet"]
KEYS = (
    "best_distance",
    "succeeded",
    "restarts",
    "median_time_to_success_s",
    "expected_time_to_success_s",
    "evaluations",
    "wall_seconds",
    "restart_distance",
    "pitch",
)


@pytest.fixture(scope="module")
def target(tmp_path_factory):
    path = tmp_path_factory.mktemp("target") / "target.wav"
    soundfile.write(str(path), toy.target(2400), toy.RATE, subtype="PCM_16")
    return path


@pytest.fixture(scope="module")
def run(target, tmp_path_factory):
    out = tmp_path_factory.mktemp("cmp") / "run"
    args = ["synth-compare", TOY, "--target", str(target), "--out", str(out)]
    args += ["--methods", "adelta,nsga2,cmaes", *RUN]
    import io
    from contextlib import redirect_stdout

    printed = io.StringIO()
    with redirect_stdout(printed):
        code = main(args)
    return out, code, printed.getvalue()


def test_cli_writes_every_file_and_the_summary_keys(run):
    out, code, printed = run
    assert code == 0
    assert "| Aδ (ours) |" in printed and "| NSGA-II |" in printed and "| CMA-ES |" in printed
    for name in ("summary.json", "table.md", "convergence.png"):
        assert (out / name).is_file(), name
    for method in ("adelta", "nsga2", "cmaes"):
        audio, rate = soundfile.read(str(out / f"best_{method}.wav"))
        assert rate == toy.RATE and len(audio) == 2400 and np.isfinite(audio).all()
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary["methods"]) == ["adelta", "nsga2", "cmaes"]
    assert summary["budget_seconds"] > 0 and summary["threshold"] > 0
    for method, row in summary["methods"].items():
        assert all(key in row for key in KEYS), (method, sorted(row))
        assert row["restarts"] == 2 and len(row["restart_distance"]) == 2
        assert row["evaluations"] > 0
    # equal wall time: each gradient-free restart ran its share of ours' loop time (one batch
    # may end past it), and the threshold is 2x the least distance over every restart
    share = summary["budget_seconds"] / 2
    for method in ("nsga2", "cmaes"):
        row = summary["methods"][method]
        assert row["seconds_per_restart"] == pytest.approx(share)
        assert max(row["restart_seconds"]) < share + 5.0
    least = min(m["best_distance"] for m in summary["methods"].values())
    assert summary["threshold"] == pytest.approx(2 * least)
    assert any(m["succeeded"] >= 1 for m in summary["methods"].values())
    assert summary["methods"]["nsga2"]["pareto_sizes"][0] >= 1


def test_an_occupied_folder_is_refused_without_force(run, target, capsys):
    out, _, _ = run
    before = (out / "summary.json").read_bytes()
    args = ["synth-compare", TOY, "--target", str(target), "--out", str(out), *RUN]
    assert main(args) == 2
    assert "--force" in capsys.readouterr().err
    assert (out / "summary.json").read_bytes() == before


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--methods", "adelta,genetic"], "unknown method(s) 'genetic'"),
        (["--methods", "tanh"], "leave tanh out of --methods"),
        (["--budget-factor", "0"], "budget factor must be a finite number > 0"),
    ],
)
def test_bad_arguments_exit_2_and_write_nothing(target, tmp_path, capsys, extra, message):
    out = tmp_path / "never"
    args = ["synth-compare", TOY, "--target", str(target), "--out", str(out), *RUN, *extra]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "dirax: error:" in err and message in err, err
    assert not out.exists()


def test_a_silent_target_is_refused_with_the_loaders_message(tmp_path, capsys):
    silent = tmp_path / "silent.wav"
    soundfile.write(str(silent), np.zeros(4000), toy.RATE, subtype="PCM_16")
    out = tmp_path / "never"
    assert main(["synth-compare", TOY, "--target", str(silent), "--out", str(out), *RUN]) == 2
    assert "silen" in capsys.readouterr().err
    assert not out.exists()


def test_method_names_are_forgiving_and_adelta_always_runs():
    assert parse_methods(None) == METHODS
    assert parse_methods("CMA-ES, NSGA2") == ("adelta", "nsga2", "cmaes")
    assert parse_methods(["ad"]) == ("adelta", "ad")
    with pytest.raises(AudioError, match="valid methods are adelta, ad, tanh, nsga2, cmaes"):
        parse_methods("adam")
