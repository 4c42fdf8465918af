"""fal of eq. (4): values, symmetry, continuity at delta, monotonicity."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hil_bench.adrc import Fal, fal
from hil_bench.errors import ParameterError

alphas = st.floats(min_value=0.01, max_value=0.99)
deltas = st.floats(min_value=1e-3, max_value=100.0)
errors = st.floats(min_value=-1e4, max_value=1e4, allow_nan=False)


def test_outside_the_band_fal_is_the_signed_power() -> None:
    assert fal(16.0, 0.5, 1.0) == pytest.approx(4.0)
    assert fal(-16.0, 0.5, 1.0) == pytest.approx(-4.0)
    assert fal(1000.0, 0.1, 10.0) == pytest.approx(1000.0**0.1)


def test_inside_the_band_fal_is_linear_with_slope_delta_to_alpha_minus_one() -> None:
    assert fal(0.5, 0.5, 4.0) == pytest.approx(0.5 / 4.0**0.5)
    assert fal(-3.0, 0.1, 10.0) == pytest.approx(-3.0 / 10.0**0.9)
    assert fal(0.0, 0.3, 2.0) == 0.0


@given(errors, alphas, deltas)
def test_fal_is_odd(eps: float, alpha: float, delta: float) -> None:
    assert fal(-eps, alpha, delta) == -fal(eps, alpha, delta)


@given(alphas, deltas)
def test_fal_is_continuous_at_delta(alpha: float, delta: float) -> None:
    at = fal(delta, alpha, delta)
    just_outside = fal(math.nextafter(delta, math.inf), alpha, delta)
    assert at == pytest.approx(delta**alpha, rel=1e-12)
    assert just_outside == pytest.approx(at, rel=1e-9)


@given(errors, errors, alphas, deltas)
def test_fal_is_monotonic(a: float, b: float, alpha: float, delta: float) -> None:
    lo, hi = min(a, b), max(a, b)
    assert fal(lo, alpha, delta) <= fal(hi, alpha, delta)


@given(errors, alphas, deltas)
def test_fal_meets_the_eso_sign_condition(eps: float, alpha: float, delta: float) -> None:
    # condition (10): e * g(e) > 0 for e != 0
    if abs(eps) > 1e-100:  # below that the product underflows
        assert eps * fal(eps, alpha, delta) > 0.0


@given(errors, alphas, deltas)
def test_fal_object_matches_the_function(eps: float, alpha: float, delta: float) -> None:
    assert Fal(alpha, delta)(eps) == pytest.approx(fal(eps, alpha, delta), rel=1e-12, abs=1e-300)


@pytest.mark.parametrize(
    ("alpha", "delta", "bad"),
    [
        (0.0, 1.0, "alpha"),
        (1.0, 1.0, "alpha"),
        (0.5, 0.0, "delta"),
        (0.5, -1.0, "delta"),
        (math.nan, 1.0, "alpha"),
        (0.5, math.inf, "delta"),
    ],
)
def test_fal_object_refuses_bad_parameters(alpha: float, delta: float, bad: str) -> None:
    with pytest.raises(ParameterError, match=f"^{bad} ="):
        Fal(alpha, delta)
