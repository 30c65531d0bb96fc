"""Aδ along the time axis (spec §6.1 tests 1, 3, 4, 6 and the gradient-theorem metric, 5).

Programs over ("t",) with t in samples (no rate pass), evaluated on the NumPy reference in
float64 unless a test says otherwise; N = 2048 samples.
"""

from __future__ import annotations

import numpy as np
import pytest

import dirax as dx
from dirax.audio.synth import WAVEFORM_FUNCTIONS

N = 2048
FREQ = 25.0 / N  # cycles per sample: 25 whole periods of 81.92 samples in N, f/sr <= 0.02
# (a non-integer period puts the jumps at every sub-sample position, as real audio does)


def render(program, params, n=N, dtype=np.float64):
    return program.render(shape=(n,), params=params, backend="numpy", dtype=dtype)


def grads(program, params, cot, method):
    return program.vjp(params, cot, method=method, backend="numpy", dtype=np.float64)


@dx.program(params={"tau": dx.param(20.3)}, axes=("t",))
def step_at_tau(t, p):
    return dx.select(t >= p.tau, 1.0, 0.0)


def test_step_gives_exactly_minus_one():
    """sum_n H(t_n - tau): two half kernels of -1/2 each where the step is sampled."""
    cot = np.ones(64)
    assert float(grads(step_at_tau, {}, cot, "adelta")["tau"]) == -1.0
    assert float(grads(step_at_tau, {}, cot, "ad")["tau"]) == 0.0


def shifted(name):
    @dx.program(params={"phi0": dx.param(0.0)}, axes=("t",), name=f"{name}_shifted")
    def program(t, p):
        return WAVEFORM_FUNCTIONS[name](FREQ * t + p.phi0)

    return program


@pytest.mark.parametrize("name", ["saw", "square"])
def test_phase_invariance_over_whole_periods(name):
    """d/dphi0 sum_n w(phi_n + phi0) = 0 over whole periods; AD sees only the saw's ramp (2N)."""
    program = shifted(name)
    cot = np.ones(N)
    adelta = float(grads(program, {"phi0": 0.123}, cot, "adelta")["phi0"])
    ad = float(grads(program, {"phi0": 0.123}, cot, "ad")["phi0"])
    assert abs(adelta) < 1e-3 * 2 * N
    if name == "saw":
        assert ad == pytest.approx(2 * N)


@pytest.mark.parametrize(("name", "slope"), [("square", -4.0), ("saw", -2.0)])
@pytest.mark.parametrize("phi0", [0.1, 0.3, 0.6, 0.85])
def test_analytic_phase_derivative(name, slope, phi0):
    """d/dphi0 <w(phi + phi0) · sin 2π phi> = slope · sin 2π phi0 (square -4, saw -2)."""
    program = shifted(name)
    phase = FREQ * (np.arange(N) + 0.5)
    cot = np.sin(2 * np.pi * phase) / N  # <., sin> as a mean over samples
    expected = slope * np.sin(2 * np.pi * phi0)
    adelta = float(grads(program, {"phi0": phi0}, cot, "adelta")["phi0"])
    ad = float(grads(program, {"phi0": phi0}, cot, "ad")["phi0"])
    assert adelta == pytest.approx(expected, rel=0.05)
    assert abs(ad) < 0.05 * abs(expected)


# --- a square/saw FM voice against box-prefiltered finite differences --------------------------

VOICE_PARAMS = {"f": 0.011, "ratio": 1.37, "index": 2.1, "phi0": 0.2}
CONTINUOUS = ("f", "ratio", "index", "phi0")


def voice(carrier, modulator, scale=1.0, shift=0.0):
    """w_c(f t + phi0 + index · w_m(ratio f t) / 2π), at t = scale·(grid coordinate) + shift."""

    @dx.program(
        params={
            "f": dx.param(0.011),
            "ratio": dx.param(1.37),
            "index": dx.param(2.1),
            "phi0": dx.param(0.2),
        },
        axes=("t",),
        name=f"voice_{carrier}_{modulator}_{scale}",
    )
    def program(t, p):
        time = t * scale + shift
        m = p.index * WAVEFORM_FUNCTIONS[modulator](p.ratio * p.f * time)
        return WAVEFORM_FUNCTIONS[carrier](p.f * time + p.phi0 + m / (2 * np.pi))

    return program


SUPER = 16  # sub-samples per sample


def prefiltered(carrier, modulator):
    """y[i] = mean of the voice over t in [i + 0.5 - 1, i + 0.5 + 1]: the U[-1, 1] kernel of the
    two half kernels, by 16x supersampling (sub-sample j at (j + 0.5)/16 - 1)."""
    fine = voice(carrier, modulator, scale=1.0 / SUPER, shift=-1.0)

    def apply(params):
        y = render(fine, params, n=SUPER * (N + 2))
        windows = np.lib.stride_tricks.sliding_window_view(y, 2 * SUPER)[::SUPER]
        return windows[:N].mean(axis=1)

    return apply


def fd_gradient(apply, params, cot, step):
    out = []
    for name in CONTINUOUS:
        up, down = dict(params), dict(params)
        up[name] += step * abs(params[name])
        down[name] -= step * abs(params[name])
        slope = (apply(up) - apply(down)) / (2 * step * abs(params[name]))
        out.append(float(np.sum(cot * slope)))
    return np.array(out)


def cosine(a, b):
    norms = np.linalg.norm(a) * np.linalg.norm(b)
    return float(a @ b / norms) if norms > 0 else 0.0  # AD's all-zero gradient: no direction


@pytest.fixture(scope="module")
def smooth_cotangent():
    n = np.arange(N)
    return np.sin(2 * np.pi * 3 * n / N) + 0.5 * np.cos(2 * np.pi * 7 * n / N)


@pytest.mark.parametrize(("carrier", "modulator"), [("square", "saw"), ("saw", "square")])
def test_fd_agreement_of_a_discontinuous_voice(carrier, modulator, smooth_cotangent):
    program = voice(carrier, modulator)
    g = grads(program, VOICE_PARAMS, smooth_cotangent, "adelta")
    adelta = np.array([float(g[k]) for k in CONTINUOUS])
    apply = prefiltered(carrier, modulator)
    sims = [
        cosine(adelta, fd_gradient(apply, VOICE_PARAMS, smooth_cotangent, h))
        for h in (1e-1, 1e-2, 1e-3, 1e-4, 1e-5)
    ]
    assert max(sims) > 0.95, sims
    ad = grads(program, VOICE_PARAMS, smooth_cotangent, "ad")
    ad_sims = [
        cosine(
            np.array([float(ad[k]) for k in CONTINUOUS]),
            fd_gradient(apply, VOICE_PARAMS, smooth_cotangent, h),
        )
        for h in (1e-2, 1e-3)
    ]
    assert max(ad_sims) < max(sims)


def test_all_sine_voice_adelta_equals_ad(smooth_cotangent):
    program = voice("sin", "sin")
    a = grads(program, VOICE_PARAMS, smooth_cotangent, "adelta")
    b = grads(program, VOICE_PARAMS, smooth_cotangent, "ad")
    for k in CONTINUOUS:
        assert float(a[k]) == pytest.approx(float(b[k]), rel=1e-9, abs=1e-9)


def ranged_voice():
    """The square/saw voice with declared ranges (the metric's segment is in range units)."""

    @dx.program(
        params={
            "f": dx.param(0.011, lo=0.005, hi=0.02),
            "ratio": dx.param(1.37, lo=0.5, hi=4.0),
            "index": dx.param(2.1, lo=0.0, hi=5.0),
            "phi0": dx.param(0.2, lo=0.0, hi=1.0),
        },
        axes=("t",),
        name="ranged_voice",
    )
    def program(t, p):
        m = p.index * WAVEFORM_FUNCTIONS["saw"](p.ratio * p.f * t)
        return WAVEFORM_FUNCTIONS["square"](p.f * t + p.phi0 + m / (2 * np.pi))

    return program


def test_gradient_theorem_metric_along_t():
    """§2.9 (Eqs. 2.55-2.57) on a random segment, kernel U[-1, 1] samples in time: Aδ's error is
    at least 5x smaller than AD's (measured: 5.4e-4 against 8.8e-3)."""
    from dirax.optimize.metrics import gradient_errors

    result = gradient_errors(
        ranged_voice(),
        None,
        ("adelta", "ad"),
        shape=(256,),
        rhs_samples=4000,
        lhs_samples=256,
        seed=0,
    )
    assert 5 * result["adelta"].mean < result["ad"].mean


def test_tiles_along_t_give_the_untiled_gradient():
    """Aδ reads neighbours along t; tiles of 500 samples (each with its halo) over 2048 give the
    one-tile result, so long clips can be evaluated with bounded memory."""
    import jax.numpy as jnp

    from dirax.backends import jax as jax_backend
    from dirax.compile import compile_graph
    from dirax.dsl.params import resolve

    program = voice("square", "saw")
    graph = compile_graph(program, "adelta")
    values = {
        k: jnp.asarray(v, jnp.float32)
        for k, v in resolve(program.params, VOICE_PARAMS, program.name).items()
    }
    cot = {"cot:0": jnp.asarray(np.cos(np.arange(N) * 0.01), jnp.float32)}
    whole = jax_backend.lower(graph, (N,), tile_samples=N)(values, cot, 0)[1]
    tiled = jax_backend.lower(graph, (N,), tile_samples=500)(values, cot, 0)[1]
    assert np.all(np.abs(np.asarray(whole)) > 1e-3)  # every parameter gets a gradient
    np.testing.assert_allclose(np.asarray(tiled), np.asarray(whole), rtol=1e-4, atol=1e-3)
