"""The rendering harness: on curved geometry the smoothing transform linearises the features
(σ_f² = Σ_j (∂f/∂x_j)² σ_j², checked against central differences of the plain program), the
hit mask is exact (background pixels stay the background exactly), and the intersection
arithmetic above the features is never smoothed."""

from __future__ import annotations

import numpy as np
import pytest

import dirax as dx
from dirax.backends import numpy_ref
from dirax.ir.ops import Op
from dirax.scenes import BACKGROUND, GEOMETRIES, SHADER_NAMES, harness, scene
from dirax.transforms.smooth import (
    SmoothingFallbackWarning,
    SmoothOptions,
    needed_nodes,
    smooth_transform,
)
from dirax.transforms.smooth.transform import NodeRule

SIZE = (48, 32)
SIGMA = 0.5
PIXELS = [(10, 7), (24, 16), (31, 20), (19, 25), (37, 11)]  # (x, y) on the curved surfaces
STEP = 1e-3


def feature_probe(geometry: str):
    """A program whose outputs are a geometry's features (plus offsets of the pixel axes, for
    central differences), and the marks its harness made while tracing."""
    marks = harness.Marks()
    cast = harness.GEOMETRY_FUNCTIONS[geometry]

    @dx.program(params={"time": dx.param(0.3), "ox": dx.param(0.0), "oy": dx.param(0.0)})
    def probe(x, y, p):
        f = cast(x + p.ox, y + p.oy, p.time, SIZE, marks).features
        return dx.vec4(f.tex_coords.x, f.tex_coords.y, f.normal.z, f.viewer_dir.x)

    return probe, marks


def evaluate(graph, params):
    values = {k: np.asarray([v], dtype=np.float64) for k, v in params.items()}
    out = numpy_ref.evaluate(graph, SIZE, values, dtype=np.float64)
    return np.stack(out.fields, axis=-1)  # (H, W, outputs)


@pytest.mark.parametrize("geometry", ["sphere", "hyperboloid"])
def test_curved_features_carry_the_linearised_variance(geometry):
    probe, marks = feature_probe(geometry)
    graph = probe.graph
    present = {n.id for n in graph.nodes}
    rules = {i: r for i, r in marks.rules.items() if i in present}
    assert {graph.outputs[i].id for i in range(4)} <= {i for i, r in rules.items() if r == "linear"}
    options = SmoothOptions(sigma=(SIGMA, SIGMA), rules=rules, with_variance=True)
    smoothed = smooth_transform(graph, options)
    stats = evaluate(smoothed, {"time": 0.3, "ox": 0.0, "oy": 0.0})
    mean, var = stats[..., :4], stats[..., 4:]
    plain = evaluate(graph, {"time": 0.3, "ox": 0.0, "oy": 0.0})
    slopes = []
    for ox, oy in ((STEP, 0.0), (0.0, STEP)):
        hi = evaluate(graph, {"time": 0.3, "ox": ox, "oy": oy})
        lo = evaluate(graph, {"time": 0.3, "ox": -ox, "oy": -oy})
        slopes.append((hi - lo) / (2 * STEP))
    expected = SIGMA**2 * (slopes[0] ** 2 + slopes[1] ** 2)
    for x, y in PIXELS:
        assert np.isfinite(plain[y, x]).all()
        np.testing.assert_allclose(mean[y, x], plain[y, x], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(var[y, x], expected[y, x], rtol=1e-4)
        assert (var[y, x, :2] > 1e-4).all()  # texture coordinates do vary across a pixel


@pytest.mark.parametrize("geometry", ["sphere", "hyperboloid"])
def test_the_intersection_above_the_features_is_not_smoothed(geometry):
    prog = scene("checkerboard", geometry, size=SIZE)
    graph = prog.graph
    declared = prog.smooth_rules
    assert "exact" in declared.values() and "linear" in declared.values()
    rules = {n.id: NodeRule(declared.get(n.id, "gaussian")) for n in graph.nodes if n.src}
    needed = needed_nodes(graph, rules)
    atan2 = [n.id for n in graph.nodes if n.op is Op.ATAN2]
    assert atan2 and not set(atan2) & needed  # atan2 (no rule) feeds only linear features
    assert len(needed) < len(graph.nodes)


def test_the_plane_states_no_rules():
    assert scene("checkerboard").smooth_rules == {}


@pytest.mark.parametrize("geometry", ["sphere", "hyperboloid"])
@pytest.mark.parametrize("name", ["checkerboard", "zigzag"])
def test_the_hit_mask_is_not_smoothed(name, geometry):
    prog = scene(name, geometry, size=SIZE)
    aliased = prog.render(*SIZE, backend="numpy")
    background = np.all(aliased == np.float32(BACKGROUND), axis=-1)
    assert 0.1 < background.mean() < 0.9  # the geometry and the background are both in view
    smoothed = dx.smooth(prog).render(*SIZE, backend="numpy")
    assert np.isfinite(smoothed).all()
    np.testing.assert_array_equal(smoothed[background], aliased[background])
    assert not np.any(np.all(smoothed[~background] == np.float32(BACKGROUND), axis=-1))
    # without the scene's own rules the silhouette is smoothed: background pixels change
    with pytest.warns(SmoothingFallbackWarning, match="atan2"):  # then atan2 is smoothed too
        blurred = dx.smooth(prog, program_rules=False).render(*SIZE, backend="numpy")
    assert np.any(blurred[background] != aliased[background])


def test_every_smoothed_scene_is_a_finite_picture_without_fallbacks(recwarn):
    for name in SHADER_NAMES:
        for geometry in GEOMETRIES:
            for parallax in ("none", "bumps", "ripples"):
                prog = scene(name, geometry, parallax, size=SIZE)
                img = dx.smooth(prog).render(*SIZE, {"time": 0.6}, backend="numpy")
                assert np.isfinite(img).all(), prog.name
                # an average of colours stays a colour (the shaders stay below ~1.4)
                assert img.min() >= -1e-3 and img.max() <= 1.5, (prog.name, img.max())
    assert not [w for w in recwarn if "smoothing rule" in str(w.message)]
