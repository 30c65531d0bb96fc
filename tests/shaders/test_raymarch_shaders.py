"""The sphere-traced built-ins `siggraph_logo` and `tf_raymarch`: parameter layout, the loop's
parameters (no random variables), agreement with the analytic `tf_raycast`, targets, and
gradients with the right sign (numpy backend at 96x96, so no JIT compile)."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

import dirax as dx
from dirax.optimize.space import resampled
from dirax.raymarching import loop_params
from dirax.shaders import BUILTINS, siggraph_logo, tf_raycast, tf_raymarch
from tests.examples.scripts import TARGETS, load_script

N = 96
ONES = np.ones((N, N, 3), np.float32)


def size_of(program) -> int:
    return sum(p.size for p in program.params)


def test_registered_with_the_dissertations_parameter_counts():
    assert BUILTINS["siggraph_logo"] is siggraph_logo and size_of(siggraph_logo) == 43
    assert BUILTINS["tf_raymarch"] is tf_raymarch and size_of(tf_raymarch) == 31
    assert siggraph_logo.default_size == (960, 960) and tf_raymarch.default_size == (640, 640)


@pytest.mark.parametrize("program", [siggraph_logo, tf_raymarch], ids=lambda p: p.name)
def test_random_variables_skip_every_parameter_the_loop_depends_on(program):
    assert loop_params(program.graph) == frozenset(program.raymarch_params)
    noisy = dx.with_random_variables(program).noisy
    assert noisy and not set(noisy) & set(program.raymarch_params)


def test_tf_raymarch_draws_what_the_analytic_ray_caster_draws():
    a = resampled(tf_raymarch, (160, 160)).render(160, 160, backend="numpy")
    b = resampled(tf_raycast, (160, 160)).render(160, 160, backend="numpy")
    assert np.mean(np.abs(a - b).max(axis=-1) > 0.05) < 0.01  # edge pixels only


def test_siggraph_target_is_drawn_independently_and_close_to_the_defaults(tmp_path):
    script = TARGETS / "draw_siggraph_logo.py"
    assert "import dirax" not in script.read_text()
    out = load_script(script).main(["--out", str(tmp_path / "t.png")])
    drawn = np.asarray(Image.open(out), np.float64) / 255
    bundled = np.asarray(Image.open(TARGETS / "siggraph_logo.png"), np.float64) / 255
    assert drawn.shape == (960, 960, 3) and np.mean(np.abs(drawn - bundled)) < 1e-3
    target = np.asarray(Image.open(TARGETS / "siggraph_logo.png").resize((N, N)), np.float64)
    render = resampled(siggraph_logo, (N, N)).render(N, N, backend="numpy")
    differing = np.mean(np.abs(render - target / 255).max(axis=-1) > 0.1)
    assert 0.02 < differing < 0.3  # the same mark, edges and colours apart
    assert target[0, 0].tolist() == [255.0, 255.0, 255.0]


@pytest.mark.parametrize(
    "program, name, index",
    [(siggraph_logo, "radius", 0), (tf_raymarch, "box0_half", 0), (tf_raymarch, "box1_half", 1)],
    ids=["siggraph-radius", "tf-bar-width", "tf-stem-height"],
)
def test_growing_the_geometry_darkens_the_white_picture(program, name, index):
    """More surface, less white background: the summed picture falls (Dirac terms only: the
    loop rule at the silhouettes and box edges). Against central differences with a step that
    moves edges by about 1.5 pixels (FD is too noisy below that at 96x96): same sign, ratio in
    [0.75, 1.35]. Measured: 1.02 (radius), 1.18 (bar width), 1.19 (stem height; its middle
    bar's outline where it meets the F's top bar is under-sampled by the O(n) flip heuristic)."""
    view = resampled(program, (N, N))
    g = view.vjp({}, ONES, method="adelta", backend="numpy")
    assert all(np.isfinite(v).all() for v in g.values())
    assert np.atleast_1d(g[name])[index] < 0
    fd = view.vjp({}, ONES, method="fd", backend="numpy", step=0.1)
    assert np.atleast_1d(fd[name])[index] < 0
    ratio = np.atleast_1d(g[name])[index] / np.atleast_1d(fd[name])[index]
    assert 0.75 < ratio < 1.35, ratio
