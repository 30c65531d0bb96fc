"""Bad input to the synth: unknown options, bad rates and lengths, GLSL export of a 1-D program."""

from __future__ import annotations

import pytest

import dirax as dx
from dirax.errors import ParamError, TraceError, UnsupportedOpError


def test_unknown_option_key_names_the_valid_ones():
    with pytest.raises(
        ParamError, match=r"unknown synth option 'nosie' \(did you mean 'noise'\?\)"
    ):
        dx.audio.synth_options({"nosie": True})
    with pytest.raises(ParamError, match="the options are: exp_release, am, noise"):
        dx.audio.fm_synth(reverb=True)


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"noise": "yes"}, "'noise' is true or false"),
        ({"noise_adsr": "mine"}, "one of \\('shared', 'own'\\)"),
        ({"butterworth_order": 3}, "one of \\(1, 2, 4\\)"),
    ],
)
def test_bad_option_values(options, match):
    with pytest.raises(ParamError, match=match):
        dx.audio.synth_options(options)


def test_bad_rate_and_samples():
    with pytest.raises(ParamError, match="sample rate is in Hz"):
        dx.audio.fm_synth(rate=0)
    synth = dx.audio.fm_synth()
    with pytest.raises(ParamError, match="samples is a positive number"):
        synth.render(samples=0)
    with pytest.raises(ParamError, match="has no parameter 'pitch'"):
        synth.render(samples=16, params={"pitch": 3.0})


def test_glsl_export_refuses_a_time_axis_program():
    with pytest.raises(UnsupportedOpError, match=r"axes \('t',\): render it with the NumPy or JAX"):
        dx.export_glsl(dx.audio.fm_synth())


def test_choice_needs_one_score_per_option():
    @dx.program(params={"mu": dx.param((0.0, 1.0))}, axes=("t",))
    def bad(t, p):
        return dx.choice([t, 2 * t, 3 * t], p.mu, p.mu)

    with pytest.raises(TraceError, match="one mu and one sigma per option: got 3 options"):
        bad.render(shape=(4,), backend="numpy")
