"""Eq. (24), the one formula for the total disturbance, and its users agree on it."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hil_bench.adrc.disturbance import total_disturbance_px_s
from hil_bench.ideal_plant import IdealImagePlant


def test_the_total_disturbance_is_the_true_image_rate_minus_the_modelled_one() -> None:
    jac = ((0.7, 0.1, 0.05), (-0.2, 0.8, 0.0))
    velocity = (40.0, -30.0, 5.0)
    u = (40.0, -30.0)
    expected = np.array(jac) @ np.array(velocity) - np.array([0.5 * u[0], 0.6 * u[1]])
    assert_allclose(total_disturbance_px_s(jac, velocity, u, (0.5, 0.6)), expected, atol=1e-12)


def test_a_process_disturbance_belongs_to_it_and_measurement_noise_does_not() -> None:
    jac = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    without = total_disturbance_px_s(jac, (0.0, 0.0, 0.0), (0.0, 0.0), (1.0, 1.0))
    with_w = total_disturbance_px_s(jac, (0.0, 0.0, 0.0), (0.0, 0.0), (1.0, 1.0), (3.0, -2.0))
    assert without == (0.0, 0.0)
    assert with_w == (3.0, -2.0)


def test_the_ideal_plant_reports_its_own_disturbance_through_the_one_formula() -> None:
    plant = IdealImagePlant(((0.5, 0.1), (0.1, 0.5)), noise_clip_px_s=5.0, seed=2)
    p0 = tuple(plant.p_px)
    u = (20.0, -10.0)
    p1 = plant.step(u, 0.01)
    rate = (np.array(p1) - np.array(p0)) / 0.01
    a = plant.total_disturbance_px_s(u, (0.45, 0.55))
    assert_allclose(a, rate - np.array([0.45 * u[0], 0.55 * u[1]]), atol=1e-9)


def test_the_ideal_plant_refuses_a_wrong_jacobian_and_non_finite_controls() -> None:
    from hil_bench.errors import ConfigError, LimitError

    with pytest.raises(ConfigError, match="2x2 or 2x3"):
        IdealImagePlant(((1.0,), (1.0,)))
    plant = IdealImagePlant(((1.0, 0.0), (0.0, 1.0)))
    with pytest.raises(LimitError, match="finite"):
        plant.step((float("nan"), 0.0), 0.01)
