"""Feature layouts of dirax.learn: declared auxiliary features (RGBx), the colour every model
sees alike, and refused declarations."""

from __future__ import annotations

import numpy as np
import pytest

import dirax as dx
from dirax.errors import LearnError
from dirax.learn.layout import (
    declare_auxiliary,
    declared_auxiliary,
    program_layout,
    trace_layout,
)
from dirax.learn.sampling import Camera, JitteredRenderer
from dirax.learn.whiten import fit_whitening
from dirax.shaders import gear, mandelbrot

PARAMS = {"r": dx.param(0.3, lo=0.2, hi=0.4), "k": dx.param(2.0, lo=1.0, hi=3.0)}


def _disc(x, y, p):
    u, v = x / 16.0 - 0.5, y / 16.0 - 0.5
    d2 = u * u + v * v
    inside = d2 < p.r * p.r
    height = dx.sqrt(dx.max(p.r * p.r - d2, 0.0)) / p.r
    normal = dx.vec3(u / p.r, v / p.r, height)
    shade = dx.cos(p.k * d2) * 0.5 + 0.5
    return inside, normal, shade


@dx.program(params=PARAMS, axes=("x", "y"))
def disc(x, y, p):
    inside, normal, shade = _disc(x, y, p)
    return dx.select(inside, dx.vec3(shade, 0.5 * shade, normal.z), dx.vec3(0.1))


@dx.program(params=PARAMS, axes=("x", "y"))
def disc_normal(x, y, p):
    inside, normal, _ = _disc(x, y, p)
    return dx.select(inside, normal, dx.vec3(0.0))


@dx.program(params=PARAMS, axes=("x", "y"))
def disc_albedo(x, y, p):
    inside, _, _ = _disc(x, y, p)
    return dx.select(inside, dx.vec3(0.8, 0.4, 0.2), dx.vec3(0.1))


declare_auxiliary(disc, normal=(disc_normal, (0, 1, 2)), albedo=(disc_albedo, (0, 1, 2)))


@pytest.fixture(scope="module")
def traced():
    return trace_layout(disc, target=None)[0]


def test_the_trace_layout_appends_the_declared_features_after_the_trace(traced):
    assert set(traced.auxiliary) == {"normal", "albedo"}
    n = traced.feature_channels
    assert traced.aux == tuple(range(n, n + 6)) and traced.channels == n + 6
    assert traced.model_channels("trace") == tuple(range(n))  # the trace model reads no aux
    assert traced.model_channels("rgbx") == (0, 1, 2, *traced.aux)
    assert traced.inputs("rgbx") == 3 + 6 + 2 and traced.inputs("rgb") == 5
    assert traced.descriptions[-6:][0] == "aux normal[0]"


def test_the_merged_graph_renders_what_the_aux_programs_render(traced):
    camera = Camera({"r": np.array([0.33]), "k": np.array([2.5])}, (0.0, 0.0))
    raw = JitteredRenderer(traced.graph, 16, 16).render([camera], np.zeros((1, 16, 16, 2)))[0]
    values = {"r": 0.33, "k": 2.5}
    assert np.allclose(raw[..., :3], disc.render(16, 16, params=values), atol=1e-5)
    normal = disc_normal.render(16, 16, params=values)
    assert np.allclose(traced.auxiliary_image(raw, "normal"), normal, atol=1e-5)
    albedo = disc_albedo.render(16, 16, params=values)
    assert np.allclose(traced.auxiliary_image(raw, "albedo"), albedo)
    assert traced.auxiliary_image(raw, "depth") is None


def test_every_model_sees_the_colour_mapped_alike_and_aux_by_its_range(traced):
    rng = np.random.default_rng(0)
    raw = rng.uniform(-1.0, 1.0, (2, 4, 4, traced.channels)).astype(np.float32)
    raw[..., :3] = rng.uniform(0.0, 1.0, (2, 4, 4, 3))
    raw[..., traced.feature_channels :] = np.where(
        np.arange(6) < 3, raw[..., traced.feature_channels :], np.abs(raw[..., -6:])
    )
    traced.whitening = fit_whitening([traced.features(raw)], traced.fingerprint())
    jitter = np.zeros((2, 4, 4, 2), np.float32)
    trace_in = traced.model_input("trace", raw, jitter)
    rgbx_in = traced.model_input("rgbx", raw, jitter)
    assert np.allclose(trace_in[..., :3], 2.0 * raw[..., :3] - 1.0)  # not by its percentiles
    assert np.allclose(rgbx_in[..., :3], trace_in[..., :3])
    assert np.allclose(rgbx_in[..., 3:6], raw[..., traced.aux[:3]])  # normal: [-1, 1] as is
    assert np.allclose(rgbx_in[..., 6:9], 2.0 * raw[..., traced.aux[3:]] - 1.0)  # albedo
    assert trace_in.shape[-1] == traced.inputs("trace")


def test_gear_declares_normal_depth_and_albedo_mandelbrot_none():
    assert [a.name for a in declared_auxiliary(gear)] == ["normal", "depth", "albedo"]
    layout = program_layout(gear)
    widths = {k: len(v) for k, v in layout.auxiliary.items()}
    assert widths == {"normal": 3, "depth": 1, "albedo": 3}
    assert layout.inputs("rgbx") == 3 + 7 + 2
    assert declared_auxiliary(mandelbrot) == () and program_layout(mandelbrot).aux == ()


@pytest.mark.parametrize(
    "features, message",
    [
        ({"shadow": (disc_normal, (0,))}, "unknown feature"),
        ({"normal": disc_normal}, r"give \(program, output indices\)"),
        ({"normal": (disc_normal, (0, 1))}, "needs 3 output indices"),
        ({"depth": (disc_normal, (5,))}, "it has 3 outputs"),
        ({"albedo": (mandelbrot, (0, 1, 2))}, "same parameters"),
    ],
)
def test_a_bad_declaration_is_refused_and_the_old_one_kept(features, message):
    before = declared_auxiliary(disc)
    with pytest.raises(LearnError, match=message):
        declare_auxiliary(disc, **features)
    assert declared_auxiliary(disc) == before
