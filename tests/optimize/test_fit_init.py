"""`dx.fit(init=...)`: restarts that start from given parameter values (`ParamSpace.inits_from`)
instead of random draws; the first pass over the given starts is exact, repeats are
perturbed, names left out are drawn, bad values are FitErrors."""

from __future__ import annotations

import numpy as np
import pytest

from dirax.errors import FitError
from dirax.optimize import session
from dirax.optimize.space import INIT_JITTER, ParamSpace, resampled
from dirax.random_variables import with_random_variables
from dirax.shaders import circle

SIZE = (32, 32)
TRUTH = {"cx": 120.0, "cy": 136.0, "r": 52.0, "color": (0.2, 0.6, 0.9)}


def test_starts_cycle_exactly_then_perturbed():
    space = ParamSpace.of(circle)
    other = TRUTH | {"cx": 90.0}
    inits = space.inits_from([TRUTH, other], 5, np.random.default_rng(0))
    assert inits.shape == (5, space.size)
    np.testing.assert_array_equal(inits[0], space.from_dict(TRUTH))
    np.testing.assert_array_equal(inits[1], space.from_dict(other))
    for row, base in ((2, TRUTH), (3, other), (4, TRUTH)):
        step = (inits[row] - space.from_dict(base)) / space.scale
        assert 0 < np.max(np.abs(step)) < 6 * INIT_JITTER
    one = space.inits_from(TRUTH, 2, np.random.default_rng(0))
    np.testing.assert_array_equal(one[0], space.from_dict(TRUTH))


def test_names_left_out_are_drawn_and_noise_scales_are_optional():
    space = ParamSpace.of(circle)
    inits = space.inits_from({"r": 40.0, "cx__scale": 0.1}, 3, np.random.default_rng(1))
    lo, hi = space.init_bounds()
    k = space.names.index("r")
    assert inits[0, k] == 40.0 and np.all(np.abs(inits[1:, k] - 40.0) < 6 * INIT_JITTER * 159)
    others = [i for i, n in enumerate(space.names) if n != "r"]
    assert np.all((inits[:, others] >= lo[others]) & (inits[:, others] <= hi[others]))
    assert len({tuple(row[others]) for row in inits}) == 3  # drawn, not copied
    noisy = ParamSpace.of(with_random_variables(circle))
    inits = noisy.inits_from({"cx__scale": 0.1}, 1, np.random.default_rng(1))
    assert inits[0, noisy.names.index("cx__scale")] == pytest.approx(0.1)


@pytest.mark.parametrize(
    ("init", "message"),
    [
        ({"radius": 3.0}, "names no parameter"),
        ({"color": (1.0, 0.0)}, "3 finite number"),
        ({"r": float("nan")}, "finite"),
        ({"r": "big"}, "finite"),
        ([], "non-empty list"),
        (["r"], "non-empty list"),
    ],
)
def test_bad_starts_are_fit_errors(init, message):
    with pytest.raises(FitError, match=message):
        ParamSpace.of(circle).inits_from(init, 2, np.random.default_rng(0))


def test_fit_from_the_answer_stays_there():
    target = resampled(circle, SIZE).render(*SIZE, TRUTH)
    result = session.fit(
        circle, target, restarts=2, iters=20, init=TRUTH, progress=False, prune=False
    )
    for name in ("cx", "cy", "r"):
        assert result.params[name] == pytest.approx(TRUTH[name], abs=3.0), name
    assert result.psnr > 25.0
    with pytest.raises(FitError, match="names no parameter"):
        session.fit(circle, target, restarts=1, iters=2, init={"rr": 1.0}, progress=False)
