"""Bad input to the gradient methods: clear errors, never NaN."""

from __future__ import annotations

import numpy as np
import pytest

import dirax as dx
from dirax.cli.main import main
from dirax.shaders import circle

COT = np.ones((16, 16, 3))


def test_unknown_method():
    with pytest.raises(dx.GradientError, match="unknown gradient method 'magic'"):
        circle.vjp({}, COT, method="magic")


@pytest.mark.parametrize("method", ["fd", "spsa"])
@pytest.mark.parametrize("step", [0.0, -1e-3, float("nan")])
def test_step_must_be_positive(method, step):
    with pytest.raises(dx.GradientError, match="step must be a positive number"):
        circle.vjp({}, COT, method=method, step=step)


def test_spsa_samples_must_be_positive():
    with pytest.raises(dx.GradientError, match="samples >= 1"):
        circle.vjp({}, COT, method="spsa", samples=0)


def test_gradient_map_of_an_unknown_parameter_suggests_the_right_one():
    with pytest.raises(dx.GradientError, match="did you mean 'r'"):
        circle.gradient_map({}, "rr", 16, 16)


def test_cotangent_of_the_wrong_shape():
    with pytest.raises(dx.ParamError, match=r"cotangent must have shape \(H, W\) \+ \(3,\)"):
        circle.vjp({}, np.ones((16, 16)), method="adelta")


def test_programs_need_sampling_axes():
    with pytest.raises(dx.TraceError, match="axes must be distinct names"):
        dx.program(axes=())(lambda p: 1.0)


def test_cli_grad_map_errors_are_clean(capsys, tmp_path):
    code = main(["grad-map", "circle", "--param", "nope", "-o", str(tmp_path / "x.png")])
    assert code == 2
    assert "has no parameter 'nope'" in capsys.readouterr().err
    code = main(
        [
            "grad-map",
            "circle",
            "--param",
            "color",
            "--component",
            "7",
            "--size",
            "8x8",
            "-o",
            str(tmp_path / "x.png"),
        ]
    )
    assert code == 2
    assert "components 0..2" in capsys.readouterr().err
