"""NLSEF (16), the control law (30) and saturation."""

import pytest

from hil_bench.adrc import NLSEF, disturbance_rejection, fal, saturate
from hil_bench.errors import ParameterError


def test_nlsef_sums_fal_of_each_error_with_its_gain() -> None:
    law = NLSEF([30.0, 5.0], alpha=0.1, delta=10.0)
    expected = 30.0 * fal(50.0, 0.1, 10.0) + 5.0 * fal(-2.0, 0.1, 10.0)
    assert law([50.0, -2.0]) == pytest.approx(expected)
    assert law.first(50.0) == pytest.approx(30.0 * fal(50.0, 0.1, 10.0))


def test_nlsef_refuses_a_wrong_number_of_errors() -> None:
    with pytest.raises(ValueError, match="expected 2 errors"):
        NLSEF([1.0, 2.0], 0.5, 1.0)([1.0])


def test_control_law_cancels_the_estimated_disturbance_and_divides_by_j_hat() -> None:
    assert disturbance_rejection(u0=50.0, z_ext=14.0, b0=0.9) == pytest.approx(40.0)
    assert disturbance_rejection(u0=0.0, z_ext=-9.0, b0=-0.45) == pytest.approx(-20.0)


def test_saturate_clamps_symmetrically_and_none_means_no_limit() -> None:
    assert saturate(120.0, 100.0) == 100.0
    assert saturate(-120.0, 100.0) == -100.0
    assert saturate(42.0, 100.0) == 42.0
    assert saturate(1e9, None) == 1e9


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"gains": [0.0], "alpha": 0.5, "delta": 1.0}, "nlsef_k0"),
        ({"gains": [1.0], "alpha": 1.5, "delta": 1.0}, "nlsef_alpha"),
        ({"gains": [1.0], "alpha": 0.5, "delta": -1.0}, "nlsef_delta_px"),
    ],
)
def test_nlsef_refuses_bad_parameters_by_name(kwargs: dict, name: str) -> None:
    with pytest.raises(ParameterError, match=f"^{name} ="):
        NLSEF(**kwargs)
