"""Requests too large for the machine (issue 14 item 4): refused before anything is allocated,
with the estimate and the machine's memory in the message, and an override; and the estimate
itself held against a measured peak."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from dirax.backends.memory import (
    MemoryEstimate,
    available_memory,
    check_memory,
    live_samples,
    parse_memory,
)
from dirax.cli.main import main
from dirax.errors import DiraxError, MemoryLimitError
from dirax.shaders.circle import circle

HUGE = "100000x100000"
SRC = str(Path(__file__).resolve().parents[2] / "src")


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def target(tmp_path_factory):
    from PIL import Image

    path = tmp_path_factory.mktemp("target") / "t.png"
    Image.new("RGB", (64, 48), (200, 100, 50)).save(path)
    return str(path)


@pytest.mark.parametrize("backend", ["jax", "numpy"])
def test_render_huge_size_refused_with_the_estimate(capsys, tmp_path, backend):
    # used to abort inside XLA (exit 134) on jax and print a MemoryError traceback on numpy
    out = tmp_path / "a.png"
    code, _, err = run(
        capsys, "render", "circle", "--size", HUGE, "--backend", backend, "-o", str(out)
    )
    assert code == 2 and err.startswith("dirax: error: ") and "Traceback" not in err
    assert "100000x100000" in err and "needs about" in err and "GiB" in err
    assert "this machine has" in err and "--max-memory" in err
    assert not out.exists()


def test_render_max_memory_refuses_and_allows(capsys, tmp_path):
    out = tmp_path / "a.png"
    code, _, err = run(
        capsys, "render", "circle", "--size", "64x64", "--max-memory", "1K", "-o", str(out)
    )
    assert code == 2 and "the limit given is 1.0 KiB" in err and not out.exists()
    code, said, _ = run(
        capsys, "render", "circle", "--size", "64x64", "--max-memory", "1G", "-o", str(out)
    )
    assert code == 0 and out.exists()


@pytest.mark.parametrize("value", ["lots", "-3G", "0", "G", "nan"])
def test_bad_max_memory_is_a_usage_error(capsys, tmp_path, value):
    code, _, err = run(
        capsys,
        "render",
        "circle",
        "--size",
        "8x8",
        f"--max-memory={value}",
        "-o",
        str(tmp_path / "a.png"),
    )
    assert code == 2 and "--max-memory" in err and "Traceback" not in err


def test_api_render_refused_and_overridden():
    with pytest.raises(MemoryLimitError, match="needs about") as raised:
        circle.render(100000, 100000, backend="numpy")
    assert isinstance(raised.value, DiraxError)
    with pytest.raises(MemoryLimitError, match="limit given"):
        circle.render(64, 64, backend="numpy", max_memory=1024)
    image = circle.render(64, 64, backend="numpy", max_memory="1G")
    assert image.shape == (64, 64, 3)


@pytest.mark.parametrize(
    "extra",
    # 10**7 restarts: refused on any machine (10**5 at this 64x48 target needs ~45 GiB)
    [["--size", HUGE], ["--restarts", "10000000"]],
    ids=["size", "restarts"],
)
def test_fit_too_large_refused_before_work(capsys, tmp_path, target, extra):
    # --size used to grow past 3 GB resizing the target; --restarts ended in RESOURCE_EXHAUSTED
    out = tmp_path / "fit"
    code, _, err = run(
        capsys,
        "fit",
        "circle",
        "--target",
        target,
        "--out",
        str(out),
        "--quiet",
        "--iters",
        "1",
        *extra,
    )
    assert code == 2 and err.startswith("dirax: error: fitting 'circle'") and "Traceback" not in err
    assert "needs about" in err and "restarts" in err and "--max-memory" in err
    assert not (out / "checkpoint.npz").exists()


def test_fit_api_max_memory(target):
    import dirax as dx

    with pytest.raises(MemoryLimitError, match="8 restarts"):
        dx.fit(circle, target, size=(32, 24), restarts=8, iters=1, progress=False, max_memory="1K")


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("30G", 30 * 2**30),
        ("512M", 512 * 2**20),
        ("1.5GiB", int(1.5 * 2**30)),
        ("2e9", 2_000_000_000),
        (4096, 4096),
        ("64k", 65536),
        ("1 TB", 2**40),
    ],
)
def test_parse_memory(text, expected):
    assert parse_memory(text) == expected


def test_available_memory_is_positive_and_named():
    nbytes, source = available_memory()
    assert nbytes > 0 and source


def test_check_memory_message_names_both_numbers():
    estimate = MemoryEstimate((("a", 3 * 2**30), ("b", 2**30)))
    with pytest.raises(MemoryLimitError) as raised:
        check_memory(estimate, "2G", "doing it", "Do less.")
    text = str(raised.value)
    assert "doing it needs about 4.0 GiB (a 3.0 GiB, b 1.0 GiB)" in text
    assert "2.0 GiB" in text and "Do less." in text
    check_memory(estimate, "5G", "doing it")  # fits: no error


def test_live_samples_counts_axes_a_value_varies_over():
    from dirax.compile import compile_graph

    graph = compile_graph(circle)
    tile = (16, 8)
    peak = live_samples(graph, tile)
    # at least the three full-tile colour outputs kept together, at most every node full
    assert 3 * 16 * 8 <= peak <= len(graph.nodes) * 16 * 8


# ---- the estimate against a measured peak ---------------------------------------------------

# Factor the estimate must stay within of the measured peak (resident memory the render adds
# in a fresh subprocess: VmHWM after resetting it, less VmRSS before; ru_maxrss where the
# reset is not allowed). Measured on a 2-core CPU box (estimate / measured): numpy 1.69 at
# 2000x2000 and 1.31 at 4000x4000, jax 1.51 and 1.31. The estimate adds up parts that are not
# all alive at once (the fields are freed before the PNG conversion), so it errs on the safe
# side.
FACTOR = 2.0
MEASURE = textwrap.dedent(
    """
    import json, resource, sys
    from dirax.cli.main import main
    from dirax.cli.render import check_render_memory
    from dirax.errors import MemoryLimitError
    from dirax.shaders.circle import circle
    backend, size, out = sys.argv[1], sys.argv[2], sys.argv[3]
    def status(key):
        with open("/proc/self/status") as f:
            return next(int(l.split()[1]) * 1024 for l in f if l.startswith(key))
    main(["render", "circle", "--size", "8x8", "--backend", backend, "-o", out])  # imports, jit
    try:  # reset the high-water mark, so that earlier transient peaks do not hide this one
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        base, peak_of = status("VmRSS:"), lambda: status("VmHWM:")
    except OSError:
        base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
        peak_of = lambda: resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    assert main(["render", "circle", "--size", size, "--backend", backend, "-o", out]) == 0
    peak = peak_of()
    w, h = map(int, size.split("x"))
    try:
        check_render_memory(circle, w, h, backend, 1)
    except MemoryLimitError as error:
        estimate = error.args[0]
    print(json.dumps({"measured": peak - base, "message": estimate}))
    """
)


@pytest.mark.parametrize("backend", ["numpy", "jax"])
def test_estimate_within_factor_of_measured_peak(tmp_path, backend):
    size = "2000x2000"
    done = subprocess.run(
        [sys.executable, "-c", MEASURE, backend, size, str(tmp_path / "a.png")],
        capture_output=True,
        text=True,
        timeout=300,
        env={"PYTHONPATH": SRC, "PATH": "/usr/bin:/bin", "JAX_PLATFORMS": "cpu"},
    )
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout.strip().splitlines()[-1])
    from dirax.cli.render import check_render_memory

    with pytest.raises(MemoryLimitError):
        check_render_memory(circle, 2000, 2000, backend, 1)
    from dirax.cli.render import image_bytes
    from dirax.compile import CompileOptions
    from dirax.program import render_estimate

    estimate = render_estimate(circle, CompileOptions(backend=backend, shape=(2000, 2000))).total
    estimate += image_bytes(2000 * 2000, 3)
    measured = report["measured"]
    assert measured > 0
    ratio = estimate / measured
    assert 1 / FACTOR <= ratio <= FACTOR, (estimate, measured, report["message"])
    assert np.isfinite(ratio)
