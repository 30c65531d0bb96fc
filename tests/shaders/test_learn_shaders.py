"""The ch. 6 denoising built-ins `trippy_heart` (a plane fractal) and `gear` (ray-marched, with
auxiliary features): registered, finite, and the NumPy and JAX backends agree."""

from __future__ import annotations

import numpy as np
import pytest

from dirax.shaders import BUILTINS, gear, trippy_heart
from dirax.shaders.gear import gear_albedo, gear_normal_depth

N = 20  # small: the gear's 48-step march is a long graph for the NumPy backend


def _scaled(program):
    """Draw the program's full frame on an N x N grid."""
    return program.derive(size=(N, N))


@pytest.mark.parametrize("program", [trippy_heart, gear], ids=lambda p: p.name)
def test_renders_finite_and_numpy_agrees_with_jax(program):
    assert BUILTINS[program.name] is program
    small = _scaled(program)
    a = np.asarray(small.render(N, N, backend="numpy"))
    b = np.asarray(small.render(N, N, backend="jax"))
    assert a.shape == (N, N, 3) and np.isfinite(a).all() and np.isfinite(b).all()
    assert np.allclose(a, b, atol=2e-3)
    assert a.std() > 0.02  # a picture, not a constant


def test_trippy_heart_changes_with_time():
    small = _scaled(trippy_heart)
    a = small.render(N, N, backend="numpy")
    b = small.render(N, N, backend="numpy", params={"time": 12.0})
    assert np.abs(a - b).mean() > 0.01


def test_gear_aux_features_are_unit_normals_depth_and_albedo_on_the_gear():
    colour = _scaled(gear).render(N, N, backend="numpy")
    nd = _scaled(gear_normal_depth).render(N, N, backend="numpy")
    albedo = _scaled(gear_albedo).render(N, N, backend="numpy")
    on = nd[..., 3] < 1.0  # the ray hit the gear
    assert 0.05 < on.mean() < 0.95
    assert np.allclose(np.linalg.norm(nd[on][:, :3], axis=-1), 1.0, atol=1e-3)
    assert np.all(nd[~on][:, :3] == 0.0) and np.all((nd[..., 3] > 0) & (nd[..., 3] <= 1))
    # off the gear the colour is the sky, which is also the albedo there
    assert np.allclose(colour[~on], albedo[~on], atol=1e-5)
    assert np.all((albedo >= 0) & (albedo <= 1))
