"""Tracking differentiators: eq. (27) (first order) and eq. (3) (second order)."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hil_bench.adrc import FirstOrderTD, SecondOrderTD

H = 1e-3


def test_first_order_td_follows_a_step_along_the_square_root_law() -> None:
    # Outside the band, e' = -r sqrt(e) for e = v - x1 > 0, so
    # sqrt(e(t)) = sqrt(e0) - r t / 2: the lag is known in closed form.
    r, e0 = 10.0, 100.0
    td = FirstOrderTD(r=r, alpha=0.5, delta=0.1, h=H)
    times = np.arange(1, 1801) * H
    x1 = np.array([td.step(e0) for _ in times])
    expected_lag = (math.sqrt(e0) - r * times / 2.0) ** 2
    assert_allclose(e0 - x1, expected_lag, atol=0.2)  # Euler error at h = 1 ms
    for _ in range(1000):
        td.step(e0)
    assert td.x1 == pytest.approx(e0, abs=0.01)
    assert td.x2 == pytest.approx(0.0, abs=0.1)


def test_first_order_td_tracks_a_sinusoid_with_the_predicted_lag_and_rate() -> None:
    # steady lag on a slope s: r sqrt(e) = s  ->  e = (s / r)**2 <= (50 / 100)**2 = 0.25 px
    amplitude, r = 50.0, 100.0
    td = FirstOrderTD(r=r, alpha=0.5, delta=0.1, h=H)
    lags, rate_errors = [], []
    for k in range(6000):
        t = k * H
        x1 = td.step(amplitude * math.sin(t))
        if t > 1.0:
            lags.append(abs(x1 - amplitude * math.sin(t)))
            rate_errors.append(abs(td.x2 - amplitude * math.cos(t)))
    assert max(lags) <= (amplitude / r) ** 2 + 0.01
    assert max(rate_errors) <= 0.01 * amplitude


def test_second_order_td_settles_on_a_step_with_zero_rate() -> None:
    td = SecondOrderTD(r=50.0, alpha=0.5, delta=0.5, beta=5.0, h=H)
    trajectory = [td.step(100.0)[0] for _ in range(5000)]
    assert max(trajectory) < 105.0  # overshoot under 5 %
    assert td.x1 == pytest.approx(100.0, abs=0.05)
    assert td.x2 == pytest.approx(0.0, abs=0.1)


def test_second_order_td_tracks_a_sinusoid_and_its_derivative() -> None:
    td = SecondOrderTD(r=200.0, alpha=0.5, delta=0.5, beta=4.0, h=H)
    errors, rate_errors = [], []
    for k in range(6000):
        t = (k + 1) * H
        x1, x2 = td.step(50.0 * math.sin(t))
        if t > 2.0:
            errors.append(abs(x1 - 50.0 * math.sin(t)))
            rate_errors.append(abs(x2 - 50.0 * math.cos(t)))
    assert max(errors) < 0.1 * 50.0
    assert max(rate_errors) < 0.15 * 50.0
