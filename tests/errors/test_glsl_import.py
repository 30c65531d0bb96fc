"""What `dx.from_glsl` / `dirax import` refuse: one error listing every construct, with its
GLSL line and column and what to do instead."""

from __future__ import annotations

import pytest

import dirax as dx
from dirax.cli.main import main
from dirax.errors import GlslImportError

HEAD = "void mainImage(out vec4 fragColor, in vec2 fragCoord) {\n"


def shader(*body: str) -> str:
    return HEAD + "".join(f"    {line}\n" for line in body) + "}\n"


@pytest.mark.parametrize(
    ("body", "where", "says"),
    [
        (["fragColor = texture(iChannel0, fragCoord);"], "2:17", "textures are not traced"),
        (["float w = fwidth(fragCoord.x);"], "2:15", "fwidth needs the neighbouring pixels"),
        (["float w = dFdx(fragCoord.x);"], "2:15", "compute the derivative analytically"),
        (["if (fragCoord.x < 3.0) discard;"], "2:28", "return a background colour"),
        (
            ["float n = fragCoord.x;", "for (int i = 0; i < int(n); i++) { fragColor.x += 1.0; }"],
            "3:25",
            "computed per pixel",
        ),
        (["float t = 0.0;", "while (t < 1.0) { t += 0.1; }"], "3:5", "a while loop"),
        (["fragColor = vec4(undeclared);"], "2:22", "not declared"),
        (["fragColor = vec4(noise(fragCoord));"], "2:22", "the function noise"),
    ],
)
def test_each_refusal_names_line_column_and_advice(body, where, says):
    with pytest.raises(GlslImportError) as error:
        dx.from_glsl(shader(*body), filename="bad.glsl")
    message = str(error.value)
    assert f"bad.glsl:{where}: " in message
    assert says in message


def test_recursion_is_refused():
    source = "float f(float x) { return x < 1.0 ? x : f(x - 1.0); }\n" + shader(
        "fragColor = vec4(f(fragCoord.x));"
    )
    with pytest.raises(GlslImportError, match=r"1:1: the function f is recursive: write"):
        dx.from_glsl(source)


def test_one_error_lists_every_construct_in_line_order():
    source = shader(
        "float a = fwidth(fragCoord.x);",
        "if (a > 1.0) discard;",
        "fragColor = texture(iChannel0, fragCoord) * dFdy(a);",
    )
    with pytest.raises(GlslImportError) as error:
        dx.from_glsl(source, filename="many.glsl")
    message = str(error.value)
    assert "4 construct(s) are not supported" in message
    lines = [line.strip().split(": ")[0] for line in message.splitlines()[1:-1]]
    assert lines == [
        "many.glsl:2:15",
        "many.glsl:3:18",
        "many.glsl:4:17",
        "many.glsl:4:49",
    ]


def test_missing_entry_point_and_syntax_errors():
    with pytest.raises(GlslImportError, match="no entry point: define void mainImage"):
        dx.from_glsl("float f(float x) { return x; }\n")
    with pytest.raises(GlslImportError, match="2:.*GLSL syntax error"):
        dx.from_glsl(shader("fragColor = vec4(1.0;"))


def test_bad_annotation_and_unknown_params():
    bad = "const float R = 0.5; // dirax: param 0\n" + shader("fragColor = vec4(R);")
    with pytest.raises(GlslImportError, match=r"1:1: an unreadable `// dirax: param` comment"):
        dx.from_glsl(bad)
    good = "const float R = 0.5;\n" + shader("fragColor = vec4(R);")
    with pytest.raises(GlslImportError, match="--params names Q, but the shader has no const"):
        dx.from_glsl(good, params=["Q"])
    with pytest.raises(GlslImportError, match="takes GLSL source text"):
        dx.from_glsl(b"void mainImage() {}")


def test_cli_import_prints_the_list_and_exits_2(tmp_path, capsys):
    path = tmp_path / "bad.glsl"
    path.write_text(shader("fragColor = texture(iChannel0, fragCoord);"), encoding="utf-8")
    target = tmp_path / "bad.py"
    assert main(["import", str(path), "-o", str(target)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("dirax: error: ") and "bad.glsl:2:17: texture(...)" in err
    assert not target.exists()  # nothing written
    assert main(["import", str(tmp_path / "none.glsl")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["import", str(path), "-o", str(tmp_path / "x.png")]) == 2
    assert "ending in .py" in capsys.readouterr().err


def test_fit_of_a_missing_glsl_file_says_so(capsys):
    assert main(["render", "nowhere/heart.glsl"]) == 2
    assert "the GLSL file does not exist" in capsys.readouterr().err


def test_a_shader_that_cannot_be_traced_is_refused_at_import():
    source = shader(
        "vec2 a = vec2(1.0);", "vec3 b = vec3(2.0);", "fragColor = vec4(a + b, 1.0, 1.0);"
    )
    with pytest.raises(GlslImportError, match="cannot be traced: .*vector sizes differ"):
        dx.from_glsl(source, filename="sizes.glsl")
