"""`dirax export SOURCE --glsl`: fit result folders, built-ins and shader files, and the clear
errors for a missing folder, a folder without params.json, bad params and bad options."""

from __future__ import annotations

import argparse
import io
import json
import shutil
import subprocess

import pytest

from dirax.cli.export import add_parser as add_export_parsers
from dirax.errors import DiraxError, ParamError, ProgramLoadError
from dirax.shaders import BUILTINS

SHADER = '''
import dirax as dx

@dx.program(params={"level": dx.param(0.25, lo=0.0, hi=1.0)}, axes=("x", "y"))
def glow(x, y, p):
    """A grey ramp."""
    return x * 0.001 + p.level
'''


def export(*argv) -> str:
    parser = argparse.ArgumentParser(prog="dirax")
    add_export_parsers(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["export", *map(str, argv)])
    out = io.StringIO()
    assert args.run(args, out) == 0
    return out.getvalue()


def fit_folder(tmp_path, params, program="circle", summary=True):
    folder = tmp_path / "fit"
    folder.mkdir()
    (folder / "params.json").write_text(json.dumps(params), encoding="utf-8")
    if summary:
        (folder / "summary.json").write_text(json.dumps({"program": program}), encoding="utf-8")
    return folder


def test_builtin_to_shadertoy_file(tmp_path):
    path = tmp_path / "circle.glsl"
    said = export("circle", "--glsl", "-o", path)
    assert f"wrote {path} (shadertoy GLSL of circle)" in said
    code = path.read_text(encoding="utf-8")
    assert "void mainImage(out vec4 fragColor, in vec2 fragCoord)" in code
    assert "const float p_r = 72.0;" in code


def test_fit_folder_writes_fitted_values_without_pruned_components(tmp_path):
    params = {"ring0_radius": 90.5, "ring2_color": [0.1, 0.2, 0.3], "$removed": ["ring1"]}
    folder = fit_folder(tmp_path, params, program="olympic_rings_5")
    said = export(folder, "--glsl", "-o", tmp_path / "rings.glsl")
    assert "without ring1" in said
    code = (tmp_path / "rings.glsl").read_text(encoding="utf-8")
    assert "const float p_ring0_radius = 90.5;" in code
    assert "const vec3 p_ring2_color = vec3(0.1, 0.2, 0.3);" in code
    assert "p_ring1_" not in code


def test_es300_flavour_to_stdout(tmp_path):
    folder = fit_folder(tmp_path, {"r": 33.0})
    code = export(folder, "--glsl", "--flavour", "es300", "-o", "-")
    assert code.startswith("#version 300 es")
    assert "uniform float p_r;  // r = 33," in code


def test_shader_file_with_default_or_given_params(tmp_path):
    shader = tmp_path / "glow.py"
    shader.write_text(SHADER, encoding="utf-8")
    assert "const float p_level = 0.25;" in export(shader, "--glsl", "-o", "-")
    values = tmp_path / "values.json"
    values.write_text('{"level": 0.5}', encoding="utf-8")
    assert "const float p_level = 0.5;" in export(shader, "--glsl", "--params", values, "-o", "-")
    folder = fit_folder(tmp_path, {"level": 0.75}, program="glow")
    code = export(folder, "--glsl", "--program", shader, "-o", "-")
    assert "const float p_level = 0.75;" in code


@pytest.mark.parametrize(
    "argv, error, message",
    [
        (["{tmp}/nothing", "--glsl"], ProgramLoadError, "the fit result folder .* does not exist"),
        (["{tmp}", "--glsl"], ParamError, "has no params.json"),
        (["circle"], DiraxError, "choose one format"),
        (["circle", "--glsl", "-o", "{tmp}/no/such/dir/x.glsl"], DiraxError, "does not exist"),
        (["nosuch.py", "--glsl"], ProgramLoadError, "does not exist"),
        (["circle", "--glsl", "--program", "ring"], DiraxError, "not one"),
    ],
)
def test_bad_sources_and_options(tmp_path, argv, error, message):
    with pytest.raises(error, match=message):
        export(*[a.format(tmp=tmp_path) for a in argv])


@pytest.mark.parametrize(
    "params, message",
    [
        (
            {"colour": [1, 0, 0]},
            "params.json: program 'circle' has no parameter 'colour' .*'color'",
        ),
        ({"r": "big"}, "parameter 'r' must be numbers, got 'big'"),
        ({"color": [1, None, 0]}, "must be numbers, got None"),
        ({"r": [1, 2]}, "takes one number, got 2"),
        ({"$removed": ["ring9"]}, "has no component 'ring9'"),
        ({"$removed": "ring1"}, "lists the components a fit pruned"),
    ],
)
def test_hand_edited_params_are_rejected_by_name(tmp_path, params, message):
    folder = fit_folder(tmp_path, params)
    with pytest.raises(ParamError, match=message):
        export(folder, "--glsl", "-o", "-")


def test_bad_summary(tmp_path):
    folder = fit_folder(tmp_path, {"r": 3.0}, summary=False)
    with pytest.raises(ProgramLoadError, match="summary.json does not exist"):
        export(folder, "--glsl", "-o", "-")
    (folder / "summary.json").write_text('{"program": "mine"}', encoding="utf-8")
    with pytest.raises(ProgramLoadError, match="not a built-in .* --program"):
        export(folder, "--glsl", "-o", "-")
    (folder / "summary.json").write_text("[1, 2", encoding="utf-8")
    with pytest.raises(ProgramLoadError, match="cannot read the program name"):
        export(folder, "--glsl", "-o", "-")


def test_not_json_params(tmp_path):
    folder = fit_folder(tmp_path, {})
    (folder / "params.json").write_text("{r: 3}", encoding="utf-8")
    with pytest.raises(ParamError, match="not valid JSON"):
        export(folder, "--glsl", "-o", "-")


@pytest.mark.parametrize("name", sorted(BUILTINS))
def test_exported_file_compiles(tmp_path, name):
    tool = shutil.which("glslangValidator")
    if tool is None:
        pytest.skip("glslangValidator not installed: apt-get install glslang-tools")
    path = tmp_path / f"{name}.frag"
    export(name, "--glsl", "--flavour", "es300", "-o", path)
    done = subprocess.run([tool, "-S", "frag", str(path)], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout


def test_export_gif_needs_a_sequence_folder(tmp_path, capsys):
    from dirax.cli.main import main

    assert main(["export", str(tmp_path), "--gif", "-o", str(tmp_path / "a.gif")]) == 2
    assert "sequence.json" in capsys.readouterr().err
    assert main(["export", "circle", "--glsl", "--gif"]) == 2
    assert "choose one format" in capsys.readouterr().err
