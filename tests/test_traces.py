"""`dx.trace` (dirax.learn.features) and the whitening (dirax.learn.whiten): rendering, row
blocks, whitening of spec ch. 6 §2.4 (Tier A 6), saving and reloading."""

from __future__ import annotations

import numpy as np
import pytest

import dirax as dx
from dirax.learn.whiten import fit_whitening, load_whitening


@dx.program(params={"cx": dx.param(-0.6, lo=-2, hi=2), "zoom": dx.param(0.08, lo=0, hi=1)})
def mandel(x, y, p):
    c_re = (x - 8.0) * p.zoom + p.cx
    c_im = (y - 6.0) * p.zoom
    zx, zy, n = c_re, c_im, 0.0 * x
    for _ in range(6):
        zx2, zy2 = zx * zx, zy * zy
        done = zx2 + zy2 > 4.0
        zx, zy = (
            dx.select(done, zx, zx2 - zy2 + c_re),
            dx.select(done, zy, 2.0 * zx * zy + c_im),
        )
        n = n + dx.select(done, 0.0, 1.0)
    v = n / 6.0
    return dx.vec3(v, v * v, dx.sin(zx))


@pytest.fixture(scope="module")
def traced():
    return dx.trace(mandel)


@pytest.fixture(scope="module")
def raw(traced):
    return traced.render(16, 12, whiten=False)


def test_render_is_hwn_float32_and_starts_with_the_rgb(traced, raw):
    assert raw.shape == (12, 16, len(traced)) and raw.dtype == np.float32
    assert np.array_equal(raw[..., :3], mandel.render(16, 12))
    assert [c.role for c in traced.channels[:3]] == ["output"] * 3


def test_row_blocks_equal_the_whole_render(traced, raw):
    row_bytes = traced.row_bytes(16)  # one row's working set
    blocks = list(traced.render_blocks(16, 12, whiten=False, max_bytes=3 * row_bytes))
    assert [r0 for r0, _ in blocks] == [0, 3, 6, 9]
    assert np.array_equal(np.concatenate([b for _, b in blocks]), raw)


def test_uneven_last_block_and_seeded_random_channels():
    @dx.program()
    def jitter(x, y, p):
        u = dx.random() + x
        return dx.sin(u * 0.3) * dx.cos(y)

    tr = dx.trace(jitter)
    whole = tr.render(8, 7, whiten=False, seed=3)
    row_bytes = tr.row_bytes(8)
    parts = list(tr.render_blocks(8, 7, whiten=False, seed=3, max_bytes=row_bytes * 3))
    assert [r0 for r0, _ in parts] == [0, 3, 6] and parts[-1][1].shape[0] == 1
    assert np.array_equal(np.concatenate([b for _, b in parts]), whole)  # RANDOM by global index
    assert not np.array_equal(whole, tr.render(8, 7, whiten=False, seed=4))


def test_whitened_render_lies_in_minus_two_two(traced, raw):
    tr = dx.trace(mandel)
    tr.fit_whitening([raw])
    feats = tr.render(16, 12)
    assert feats.shape == raw.shape and np.isfinite(feats).all()
    assert feats.min() >= -2.0 and feats.max() <= 2.0
    assert np.allclose(feats, tr.whitening.apply(raw))


def test_training_distribution_maps_into_minus_one_one():
    rng = np.random.default_rng(0)
    data = np.stack([rng.normal(3.0, 2.0, 5000), rng.exponential(1.0, 5000)], axis=-1)
    w = fit_whitening(data, "layout")
    out = w.apply(data)
    assert out.min() >= -1.0 and out.max() <= 1.0
    assert not w.discrete.any()
    p5, p95 = np.percentile(data[:, 0], [5, 95])
    assert np.isclose(w.lo[0], p5 - 2 * (p95 - p5)) and np.isclose(w.hi[0], p95 + 2 * (p95 - p5))


def test_discrete_features_are_not_clamped():
    values = np.array([0.0] * 90 + [1.0] * 5 + [7.0] * 5)  # 3 values; percentiles would clamp 7
    w = fit_whitening(values[:, None], "layout")
    assert w.discrete[0] and w.lo[0] == 0.0 and w.hi[0] == 7.0
    assert np.allclose(w.apply(np.array([[0.0], [7.0]]))[:, 0], [-1.0, 1.0])
    many = np.linspace(0, 1, 11)  # 11 distinct values: clamped
    assert not fit_whitening(many[:, None], "layout").discrete[0]


def test_extremes_become_finite_and_nan_the_low_end():
    rng = np.random.default_rng(1)
    train = rng.normal(0.0, 1.0, (4000, 1))
    train[:5] = [[1e30], [np.inf], [-np.inf], [np.nan], [-1e30]]
    w = fit_whitening(train, "layout")
    assert np.isfinite(w.lo).all() and np.isfinite(w.hi).all()
    test = np.array([[1e30], [np.inf], [-np.inf], [np.nan], [-1e30], [0.0]])
    out = w.apply(test)[:, 0]
    assert np.isfinite(out).all() and out.min() >= -2.0 and out.max() <= 2.0
    assert out[0] == 2.0 and out[1] == 2.0 and out[2] == -2.0 and out[4] == -2.0
    assert out[3] == -1.0  # NaN -> the low end of the range, which maps to -1


def test_constant_channel_maps_to_zero():
    w = fit_whitening(np.full((50, 1), 4.0), "layout")
    assert np.allclose(w.apply(np.array([[4.0], [np.nan]])), 0.0)


def test_whitening_save_load_round_trip(tmp_path, traced, raw):
    w = fit_whitening(raw, traced.fingerprint)
    path = tmp_path / "whitening.npz"
    w.save(path)
    again = load_whitening(path, traced.fingerprint)
    assert np.array_equal(again.apply(raw), w.apply(raw))
    tr = dx.trace(mandel, whitening=str(path))
    assert np.array_equal(tr.render(16, 12), w.apply(raw))


def test_channels_describe_their_origin(traced):
    named = [c for c in traced.channels if "done = zx2 + zy2 > 4.0" in c.where]
    assert named and named[0].op in ("add", "gt")
    assert "test_traces.py:" in named[0].where
    leaves = [c.where for c in traced.channels if c.op in ("axis", "param")]
    assert "axis x" in leaves


def test_layout_fingerprint_depends_on_layout():
    a, b = dx.trace(mandel), dx.trace(mandel, target=10)
    assert a.fingerprint == dx.trace(mandel).fingerprint
    assert a.fingerprint != b.fingerprint and len(b) < len(a)


def test_facade_exports_trace():
    assert dx.trace.__module__ == "dirax.learn.features"
    assert "trace" in dx.__all__ and "TracedProgram" in dx.__all__


def test_row_working_set_counts_the_graph(traced):
    nodes = len(traced.graph().nodes)
    assert traced.row_bytes(10) == 10 * 4 * (nodes + len(traced)) and nodes > len(traced)
