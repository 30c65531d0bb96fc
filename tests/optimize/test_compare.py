"""`compare` and `dirax compare`: a quick run writes table.md, convergence.png, compare.json
and a folder per method, every method shares ours' threshold and time budget, FD*/SPSA* keep
their best variant, and bad settings are refused before anything runs."""

from __future__ import annotations

import argparse
import contextlib
import copy
import io
import json
import math

import numpy as np
import pytest

from dirax.cli.compare import add_parser as add_compare_parsers
from dirax.errors import DiraxError, FitError
from dirax.optimize.compare import LABELS, METHODS, compare, markdown_table, parse_methods
from dirax.optimize.images import save_png
from dirax.optimize.space import resampled
from dirax.shaders import circle

SIZE = (48, 48)
TRUTH = {"cx": 120.0, "cy": 135.0, "r": 50.0, "color": [0.2, 0.7, 0.9]}
RESTARTS, ITERS = 2, 200


@pytest.fixture(scope="module")
def target():
    return np.asarray(resampled(circle, SIZE).render(*SIZE, TRUTH), dtype=np.float32)


@pytest.fixture(scope="module")
def quick(target, tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    stderr = io.StringIO()
    with contextlib.redirect_stderr(stderr):
        result = compare(
            circle, target, restarts=RESTARTS, iters=ITERS, seed=1, out=out, quick=True
        )
    return result, out, stderr.getvalue()


def test_quick_compare_writes_every_file_with_a_row_per_method(quick):
    result, out, _ = quick
    assert list(result.runs) == list(METHODS)
    for name in ("table.md", "convergence.png", "compare.json"):
        assert (out / name).stat().st_size > 0
    for name in METHODS:
        assert (out / name / "params.json").is_file()
        assert (out / name / "convergence.png").is_file()
    table = (out / "table.md").read_text()
    rows = [line for line in table.splitlines() if line.startswith("| ")][1:]
    assert [row.split(" | ")[0].removeprefix("| ") for row in rows] == [LABELS[m] for m in METHODS]
    assert "(best of 2)" in table and "quick" in table
    doc = json.loads((out / "compare.json").read_text())
    assert set(doc["methods"]) == set(METHODS)
    counts = {m: 2 if m in ("fd", "spsa") else 1 for m in METHODS}
    assert doc["settings"]["variants"] == counts


def test_every_method_shares_ours_threshold_and_budget(quick):
    result, out, _ = quick
    ours = result.runs["ours"]
    assert result.threshold == pytest.approx(2.0 * np.nanmin(ours.errors))
    for run in result.runs.values():
        assert run.result.success["threshold"] == pytest.approx(result.threshold)
        assert run.times.shape == run.errors.shape and run.times.shape[1] == RESTARTS
    assert result.budget_seconds == pytest.approx(2.0 * ours.result.wall_seconds)
    for name in ("o-wo", "fd", "spsa", "ad"):  # time-limited fits
        config = result.runs[name].result.config
        assert config.time_limit == pytest.approx(result.budget_seconds)
    for name in ("cma-es", "nelder-mead", "powell"):  # the budget shared by the restarts
        settings = result.runs[name].result.settings
        assert settings["time_budget_s"] == pytest.approx(result.budget_seconds / RESTARTS)
        assert settings["max_evals"] == ITERS * (2 * 6 + 1)
    doc = json.loads((out / "compare.json").read_text())
    assert {m["success"]["threshold"] for m in doc["methods"].values()} == {result.threshold}


def test_fd_and_spsa_keep_their_best_variant_and_spsa_is_scaled(quick):
    result, _, log = quick
    for name in ("fd", "spsa"):
        run = result.runs[name]
        assert len(run.tried) == 2
        assert run.best_error == min(v["best_mse"] for v in run.tried)
        assert run.variant in {v["variant"] for v in run.tried}
    assert all(v["iters"] >= ITERS for v in result.runs["spsa"].tried)
    for name in METHODS:  # progress names each method as it runs
        assert f"] {LABELS[name]}" in log


def test_a_method_that_never_succeeded_shows_a_cross(quick):
    result = copy.copy(quick[0])
    result.runs = dict(result.runs)
    never = copy.copy(result.runs["ad"])
    never.result = copy.copy(never.result)
    never.result.success = dict(never.result.success, succeeded=0)
    never.result.success |= {"median_success_time_s": None, "expected_time_to_success_s": None}
    result.runs["ad"] = never
    [row] = [line for line in markdown_table(result).splitlines() if line.startswith("| AD ")]
    assert row.split(" | ")[2:5] == [f"0/{RESTARTS}", "×", "×"]


def test_method_names_are_normalised_and_ours_always_runs():
    assert parse_methods(None) == METHODS
    assert parse_methods("CMA_ES, powell") == ("ours", "cma-es", "powell")
    assert parse_methods(["O/wo", "Nelder-Mead", "spsa"]) == ("ours", "o-wo", "spsa", "nelder-mead")


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        (
            {"methods": "ours,simplex"},
            DiraxError,
            "unknown method.*'simplex'.*valid methods are " + ", ".join(METHODS),
        ),
        ({"budget_factor": 0}, FitError, "budget factor must be a finite number > 0"),
        ({"budget_factor": -2.0}, FitError, "budget factor"),
        ({"budget_factor": math.nan}, FitError, "budget factor"),
        ({"restarts": 0}, FitError, "restarts must be a positive integer, got 0"),
        ({"iters": 0}, FitError, "iters must be a positive integer"),
    ],
)
def test_bad_settings_are_refused_before_anything_runs(target, kwargs, error, match):
    with pytest.raises(error, match=match):
        compare(circle, target, progress=False, **kwargs)


def _cli(argv):
    parser = argparse.ArgumentParser(prog="dirax")
    add_compare_parsers(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    out = io.StringIO()
    return args.run(args, out), out.getvalue()


def test_cli_compare_prints_the_table_and_the_files(target, tmp_path):
    image = tmp_path / "target.png"
    save_png(image, target)
    out = tmp_path / "cmp"
    argv = ["compare", "circle", "--target", str(image), "--size", "48x48", "--restarts", "2"]
    argv += ["--iters", "100", "--methods", "nelder-mead", "--quick", "--quiet"]
    argv += ["--out", str(out)]
    status, text = _cli(argv)
    assert status == 0
    assert "| Ours |" in text and "| Nelder-Mead |" in text and "| Powell |" not in text
    assert f"wrote {out / 'table.md'}" in text and f"wrote {out / 'nelder-mead'}/" in text
    assert (out / "nelder-mead" / "result.png").is_file()


@pytest.mark.parametrize(
    ("extra", "error", "match"),
    [
        (["--methods", "ours,bogus"], DiraxError, "valid methods are ours, o-wo"),
        (["--budget-factor", "0"], FitError, "budget factor must be a finite number > 0"),
        (["--restarts", "0"], FitError, "restarts must be a positive integer"),
    ],
)
def test_cli_bad_input_is_a_dirax_error(tmp_path, extra, error, match):
    argv = ["compare", "circle", "--target", "unused.png", "--out", str(tmp_path), *extra]
    with pytest.raises(error, match=match):
        _cli(argv)
