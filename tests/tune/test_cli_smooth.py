"""`dirax smooth` end to end on a tiny program, and `dirax render --smooth` good and bad."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from dirax.cli.main import main
from dirax.tune import parse_budget
from dirax.tune.gl import gl_available
from dirax.tune.variants import TuneError

PROGRAMS = Path(__file__).with_name("programs.py")


@pytest.fixture(scope="module")
def tuned(tmp_path_factory):
    folder = tmp_path_factory.mktemp("tune")
    src = folder / "progs.py"
    shutil.copy(PROGRAMS, src)
    out = folder / "out"
    out.mkdir()
    (out / "variant_99.json").write_text("{}")  # left by an earlier run with a longer front
    code = main(
        [
            "smooth",
            "--force",  # that earlier run is replaced (without --force its folder is refused)
            f"{src}:tiny",
            "--tune",
            "20s",
            "--out",
            str(out),
            "--size",
            "40x24",
            "--population",
            "10",
            "--generations",
            "3",
            "--truth-samples",
            "400",
            "--image-spp",
            "16",
            "--mc-samples",
            "2,4,8",
            "--max-ss",
            "16",
            "--quiet",
            "--seed",
            "4",
        ]
    )
    assert code == 0
    return src, out


def test_smooth_writes_every_report(tuned, capsys):
    src, out = tuned
    for name in ("pareto.png", "strip.png", "rules.md", "front.json", "variant_00.json"):
        assert (out / name).is_file(), name
    front = json.loads((out / "front.json").read_text())
    assert front["program"] == "tiny" and front["front"]
    assert front["timer"] == ("gl" if gl_available() else "jax")  # --timer auto
    times = [m["time"] for m in front["front"]]
    errors = [m["error"] for m in front["front"]]
    assert times == sorted(times) and errors == sorted(errors, reverse=True)  # a real front
    # the 8 all-same variants (none, dorn, gaussian x 3 rho, mc x 3 counts) always run; how many
    # more fit in the 20 s budget depends on the machine's load
    assert front["search"]["evaluations"] >= 8 and front["dorn_search"]["evaluations"] >= 2
    assert [s["n"] for s in front["supersampling"]] == [2, 4, 8, 16]
    assert all((out / m["file"]).is_file() for m in front["front"])
    on_disk = sorted(p.name for p in out.glob("variant_*.json"))
    assert on_disk == sorted(m["file"] for m in front["front"])  # no stale variant files
    assert "| Pareto frontier |" in (out / "rules.md").read_text()
    assert Image.open(out / "pareto.png").size[0] > 300


def test_render_smooth_variant(tuned, tmp_path, capsys):
    src, out = tuned
    front = json.loads((out / "front.json").read_text())
    best = min(front["front"], key=lambda m: m["error"])
    png = tmp_path / "aa.png"
    code = main(
        [
            "render",
            f"{src}:tiny",
            "--smooth",
            str(out / best["file"]),
            "-o",
            str(png),
            "--size",
            "40x24",
        ]
    )
    assert code == 0 and png.is_file()
    plain = tmp_path / "plain.png"
    assert main(["render", f"{src}:tiny", "-o", str(plain), "--size", "40x24"]) == 0
    a, b = (np.asarray(Image.open(p), dtype=float) for p in (png, plain))
    if best["error"] < 0.99:  # a smoothed variant renders differently from the program
        assert np.abs(a - b).mean() > 0.5


def test_render_smooth_variant_with_constant_rho(tuned, tmp_path):
    # a variant whose rules measure rho by sampling (the constant-rho mode): the memory check
    # before the render must not need that measurement (it refused such variants, and a tune
    # that stops early under load can put one at the end of the front)
    src, out = tuned
    data = json.loads((out / "variant_00.json").read_text())
    binary = [entry for entry in data["nodes"] if "rho" in entry]
    assert binary, "the tiny program has comparisons to smooth"
    for entry in binary:
        entry.update(rule="gaussian", rho="constant")
    variant = tmp_path / "constant_rho.json"
    variant.write_text(json.dumps(data))
    png = tmp_path / "aa.png"
    args = ["render", f"{src}:tiny", "--smooth", str(variant), "-o", str(png), "--size", "40x24"]
    assert main(args) == 0 and png.is_file()
    assert np.isfinite(np.asarray(Image.open(png), dtype=float)).all()


def _bad_render(src, variant, tmp_path, capsys, spec=None):
    png = tmp_path / "keep.png"
    png.write_bytes(b"untouched")
    code = main(["render", spec or f"{src}:tiny", "--smooth", str(variant), "-o", str(png)])
    assert code == 2
    assert png.read_bytes() == b"untouched"  # nothing overwritten
    return capsys.readouterr().err


def test_render_smooth_refuses_another_programs_variant(tuned, tmp_path, capsys):
    src, out = tuned
    err = _bad_render(src, out / "variant_00.json", tmp_path, capsys, f"{src}:other")
    assert "tuned for program 'tiny'" in err and "not for 'other'" in err


def test_render_smooth_bad_files(tuned, tmp_path, capsys):
    src, out = tuned
    broken = tmp_path / "broken.json"
    broken.write_text('{"format": ')
    assert "invalid JSON" in _bad_render(src, broken, tmp_path, capsys)
    data = json.loads((out / "variant_00.json").read_text())
    data["nodes"][0]["rule"] = "blurry"
    unknown = tmp_path / "unknown.json"
    unknown.write_text(json.dumps(data))
    assert "unknown smoothing rule 'blurry'" in _bad_render(src, unknown, tmp_path, capsys)
    assert "does not exist" in _bad_render(src, tmp_path / "none.json", tmp_path, capsys)


def test_smooth_rejects_a_bad_budget(tmp_path, capsys):
    code = main(["smooth", f"{PROGRAMS}:tiny", "--tune", "ten minutes", "--out", str(tmp_path)])
    assert code == 2
    assert "cannot read the tuning budget 'ten minutes'" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize(
    ("text", "seconds"),
    [("10m", 600.0), ("90s", 90.0), ("1h", 3600.0), ("1.5m", 90.0), ("45", 45.0), (12, 12.0)],
)
def test_budget_parsing(text, seconds):
    assert parse_budget(text) == seconds


@pytest.mark.parametrize("bad", ["", "10 minutes", "m", "-5s", "0", "1e3", True, [10], "10mh"])
def test_budget_errors(bad):
    with pytest.raises(TuneError, match="budget"):
        parse_budget(bad)


def test_render_smooth_rebuilds_the_scene_a_variant_names(tmp_path, capsys):
    from dirax import scenes
    from dirax.tune.api import resolve_program
    from dirax.tune.variants import Gene, Space, save_variant

    program, scene = resolve_program(scenes.scene("circles", "plane", "ripples"))
    assert scene == {"name": "circles", "geometry": "plane", "parallax": "ripples"}
    space = Space.of(program)
    path = save_variant(
        tmp_path / "v.json", space, space.uniform(Gene("dorn")), scene=scene, size=[480, 320]
    )
    png = tmp_path / "aa.png"
    assert (
        main(["render", "circles", "--smooth", str(path), "-o", str(png), "--size", "32x16"]) == 0
    )
    assert png.is_file()
    wrong = _bad_render(None, path, tmp_path, capsys, "checkerboard")
    assert "tuned for the scene 'circles'" in wrong


def test_render_smooth_refuses_a_rescale(tuned, tmp_path, capsys):
    src, out = tuned
    front = json.loads((out / "front.json").read_text())
    variant = str(out / front["front"][0]["file"])
    png = tmp_path / "aa.png"
    code = main(["render", f"{src}:tiny", "--smooth", variant, "-o", str(png), "--scale", "0.5"])
    assert code == 2 and not png.exists()
    assert "cannot be rescaled (--scale); --size crops" in capsys.readouterr().err
