"""The shared argument helpers of `dirax.cli.args`: one parse_size for every --size."""

from __future__ import annotations

import pytest

from dirax.cli.args import parse_size
from dirax.errors import DiraxError


def test_parse_size():
    assert parse_size("960x640") == (960, 640)
    assert parse_size("7X9") == (7, 9)


@pytest.mark.parametrize("text", ["256", "0x4", "4x", "ax3"])
def test_parse_size_refuses_other_forms(text):
    with pytest.raises(DiraxError, match="--size"):
        parse_size(text)
