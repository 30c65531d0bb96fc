"""The built-in shaders: they render on both backends alike, declare sane parameters, and the
demo (olympic_rings) draws the interlocking five-ring logo with five rings hidden."""

from __future__ import annotations

import math

import numpy as np
import pytest

import dirax as dx
from dirax.errors import ProgramLoadError
from dirax.scenes import SHADER_NAMES
from dirax.shaders import BUILTINS, DEFAULT_SIZE, default_size, get, olympic_rings

# Geometric parameters shrunk so that each default layout fits the small test image.
SMALL = {
    "circle": ((64, 48), {"cx": 30.0, "cy": 22.0, "r": 15.3}),
    "ring": ((64, 48), {"cx": 31.0, "cy": 25.0, "r": 17.2, "stroke": 4.1}),
    "rectangle": ((64, 48), {"cx": 32.0, "cy": 40.0, "width": 20.3, "height": 25.7}),
    "olympic_rings": ((96, 64), None),  # scaled below
    "olympic_rings_5": ((96, 64), None),
}
# the 2D shaders built from circles and boxes; celtic_knot and tf_raycast have their own tests
FLAT = sorted(SMALL)
GEOMETRY_SUFFIXES = ("_center", "_radius")


def small_params(name: str) -> tuple[tuple[int, int], dict]:
    size, params = SMALL[name]
    if params is not None:
        return size, params
    scale = 0.1  # 960x640 -> 96x64; tilts and ratios are scale-free
    out = {}
    for key, value in BUILTINS[name].defaults.items():
        if key.endswith(GEOMETRY_SUFFIXES):
            out[key] = np.asarray(value) * scale
    return size, out


def test_registry_names_every_builtin():
    assert set(BUILTINS) == {
        "circle",
        "ring",
        "rectangle",
        "olympic_rings",
        "olympic_rings_5",
        "celtic_knot",
        "tf_raycast",
        "tf_raymarch",
        "siggraph_logo",
        "rope",
        "mandelbrot",  # ch. 6 (dirax learn denoise)
        "trippy_heart",
        "gear",
        *SHADER_NAMES,  # the ch. 5 benchmark's base shaders (dirax.scenes)
    }
    for name, program in BUILTINS.items():
        assert isinstance(program, dx.Program)
        assert program.name == name
        assert get(name) is program
        assert program.axes == ("x", "y")
        assert program.__doc__ and program.__doc__.strip()


def test_get_unknown_name_lists_builtins():
    with pytest.raises(ProgramLoadError) as info:
        get("cirlce")
    message = str(info.value)
    assert "'cirlce'" in message
    for name in BUILTINS:
        assert name in message


@pytest.mark.filterwarnings("ignore::dirax.ParamRangeWarning")  # hidden rings scaled too
@pytest.mark.parametrize("name", FLAT)
def test_numpy_and_jax_agree(name):
    (w, h), params = small_params(name)
    program = BUILTINS[name]
    ref = program.render(w, h, params, backend="numpy")
    out = program.render(w, h, params, backend="jax")
    assert ref.shape == (h, w, 3)
    np.testing.assert_allclose(out, ref, atol=1e-4)
    # something is drawn and something is background
    assert len(np.unique(ref.reshape(-1, 3), axis=0)) >= 2


def test_parameter_counts():
    components = {name: sum(p.size for p in prog.params) for name, prog in BUILTINS.items()}
    assert {k: components[k] for k in FLAT} == {
        "circle": 6,
        "ring": 7,
        "rectangle": 8,
        "olympic_rings": 80,
        "olympic_rings_5": 40,
    }
    assert components["celtic_knot"] == 42
    assert len(olympic_rings.params) == 50  # 10 rings x (center, radius, ratio, tilt, color)


@pytest.mark.parametrize("name", sorted(BUILTINS))
def test_every_parameter_has_a_range_containing_its_default(name):
    for p in BUILTINS[name].params:
        assert all(math.isfinite(v) for v in (*p.lo, *p.hi)), p.name
        assert all(lo <= d <= hi for lo, d, hi in zip(p.lo, p.default, p.hi, strict=True))


@pytest.mark.parametrize("name", FLAT)
def test_dirac_parameters_are_geometry_not_colour(name):
    info = BUILTINS[name].info()
    by_name = {p["name"]: p for p in info["params"]}
    for pname, p in by_name.items():
        size = p["shape"][0] if p["shape"] else 1
        if pname.endswith("color"):
            assert p["dirac"] == [], pname
        else:
            assert p["dirac"] == list(range(size)), pname
    assert not any(info["output_continuous"])


def test_default_sizes():
    assert default_size(olympic_rings) == (960, 640)
    assert default_size(BUILTINS["circle"]) == DEFAULT_SIZE == (256, 256)


def test_rectangle_stands_on_its_bottom_centre():
    img = BUILTINS["rectangle"].render(
        64, 64, {"cx": 32, "cy": 50, "width": 20, "height": 30, "angle": 0.0}, backend="numpy"
    )
    lit = img.sum(axis=-1) > 0
    rows, cols = np.nonzero(lit)
    assert (rows.min(), rows.max()) == (20, 49)  # y in (20, 50)
    assert (cols.min(), cols.max()) == (22, 41)  # x in (22, 42)


def _crossings(c0, c1, r):
    """The two points where circles of radius r around c0 and c1 cross, left one first."""
    c0, c1 = np.asarray(c0), np.asarray(c1)
    d = np.linalg.norm(c1 - c0)
    mid = (c0 + c1) / 2
    h = math.sqrt(r * r - (d / 2) ** 2)
    normal = np.array([-(c1 - c0)[1], (c1 - c0)[0]]) / d
    points = sorted([mid + h * normal, mid - h * normal], key=lambda q: q[0])
    return [tuple(int(v) for v in q) for q in points]


@pytest.fixture(scope="module")
def logo():
    return olympic_rings.render(960, 640)  # jax, ~0.2 s


def test_logo_rings_interlock(logo):
    """Each bottom ring is in front at its left crossing with a top ring, behind at the right."""
    d = olympic_rings.defaults
    for top, bottom in [(0, 3), (1, 3), (1, 4), (2, 4)]:
        mid_radius = d[f"ring{top}_radius"] * (1 + d[f"ring{top}_ratio"]) / 2
        left, right = _crossings(d[f"ring{top}_center"], d[f"ring{bottom}_center"], mid_radius)
        np.testing.assert_allclose(logo[left[1], left[0]], d[f"ring{bottom}_color"], atol=1e-3)
        np.testing.assert_allclose(logo[right[1], right[0]], d[f"ring{top}_color"], atol=1e-3)


def test_logo_background_is_white_and_hidden_rings_invisible(logo):
    np.testing.assert_allclose(logo[5, 5], [1.0, 1.0, 1.0])
    far = {f"ring{i}_center": (-5000.0, -5000.0) for i in range(5, 10)}
    with pytest.warns(dx.ParamRangeWarning):
        without = olympic_rings.render(960, 640, far)
    np.testing.assert_array_equal(logo, without)
    # all five logo colours appear
    for i in range(5):
        color = np.asarray(olympic_rings.defaults[f"ring{i}_color"], dtype=np.float32)
        assert np.any(np.all(np.abs(logo - color) < 1e-3, axis=-1)), i
