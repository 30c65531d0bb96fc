"""The option dataclasses that `dx.fit`, `fit_sequence` and `run_baseline` build from their
keywords: one field per keyword, with the same default, so that calling the function and
calling its `*_with` twin with a default-built options object are the same request."""

from __future__ import annotations

import dataclasses
import inspect

import pytest

from dirax.optimize import baselines, sequence, session

PAIRS = [
    (session.fit, session.FitOptions, {"config_options": "options"}),
    (sequence.fit_sequence, sequence.SequenceOptions, {"config_options": "options"}),
    (baselines.run_baseline, baselines.BaselineOptions, {}),
]


@pytest.mark.parametrize(("function", "options", "renamed"), PAIRS)
def test_options_have_one_field_per_keyword_with_its_default(function, options, renamed):
    keywords = {
        name: p
        for name, p in inspect.signature(function).parameters.items()
        if p.kind in (p.KEYWORD_ONLY, p.VAR_KEYWORD)
    }
    fields = {renamed.get(f.name, f.name): f for f in dataclasses.fields(options)}
    assert set(fields) == set(keywords)
    for name, field in fields.items():
        parameter = keywords[name]
        if parameter.kind is parameter.VAR_KEYWORD:
            assert field.default_factory() == {}, name
        elif parameter.default is parameter.empty:
            assert field.default is dataclasses.MISSING, name
        else:
            assert field.default == parameter.default, name
