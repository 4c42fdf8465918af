"""Extended state observers: eq. (28) and the general eq. (8)."""

import math
from collections.abc import Callable

import pytest

from hil_bench.adrc import ExtendedStateObserver, SecondOrderESO, controller_preset

TABLE1 = controller_preset("table1").x


def _observe(
    disturbance: Callable[[float], float], h: float, duration_s: float, settle_s: float
) -> tuple[float, float]:
    """Run the Table I ESO on p' = a(t) + J_hat u; worst |z1 - p| and |z2 - a| after settle_s."""
    j_hat = TABLE1.j_hat_px_per_mm
    eso = SecondOrderESO(
        TABLE1.eso_b1,
        TABLE1.eso_alpha1,
        TABLE1.eso_delta1_px,
        TABLE1.eso_b2,
        TABLE1.eso_alpha2,
        TABLE1.eso_delta2_px,
        j_hat,
        h,
    )
    p, u_applied = 0.0, 0.0
    worst_p, worst_a = 0.0, 0.0
    for k in range(round(duration_s / h)):
        t = k * h
        z1, z2 = eso.step(p, u_applied)  # y(t) and the u held over the period before t
        u_applied = 10.0 * math.sin(t)  # a known, persistently exciting input (mm/s)
        p += h * (disturbance(t) + j_hat * u_applied)
        # Han's discrete form: after the step at t, z1 is the estimate of p at t + h
        if t >= settle_s:
            worst_p = max(worst_p, abs(z1 - p))
            worst_a = max(worst_a, abs(z2 - disturbance(t)))
    return worst_p, worst_a


@pytest.mark.parametrize("h", [0.001, 0.02])
def test_eso_estimates_a_constant_disturbance(h: float) -> None:
    # a = 20 px/s: after 3 s, z1 within 0.05 px of p and z2 within 0.5 px/s of a
    worst_p, worst_a = _observe(lambda t: 20.0, h, 8.0, 3.0)
    assert worst_p < 0.05
    assert worst_a < 0.5


@pytest.mark.parametrize("h", [0.001, 0.02])
def test_eso_estimates_a_sinusoidal_disturbance(h: float) -> None:
    # a = 20 sin(0.5 t) px/s: after 3 s, z1 within 0.5 px and z2 within 4 px/s (20 % of
    # the amplitude: the observer lags a moving disturbance; we measure 3.1 px/s)
    worst_p, worst_a = _observe(lambda t: 20.0 * math.sin(0.5 * t), h, 15.0, 3.0)
    assert worst_p < 0.5
    assert worst_a < 4.0


def test_general_eso_of_order_two_matches_the_second_order_eso() -> None:
    p = TABLE1
    general = ExtendedStateObserver(
        [(p.eso_b1, p.eso_alpha1, p.eso_delta1_px), (p.eso_b2, p.eso_alpha2, p.eso_delta2_px)],
        b0=p.j_hat_px_per_mm,
        h=0.02,
    )
    special = SecondOrderESO(
        p.eso_b1,
        p.eso_alpha1,
        p.eso_delta1_px,
        p.eso_b2,
        p.eso_alpha2,
        p.eso_delta2_px,
        p.j_hat_px_per_mm,
        0.02,
    )
    for k in range(200):
        y, u = 30.0 * math.sin(0.1 * k), 5.0 * math.cos(0.2 * k)
        z_general = general.step(y, u)
        z_special = special.step(y, u)
        assert z_general == pytest.approx(list(z_special), rel=1e-12, abs=1e-12)


def test_third_order_eso_observes_a_double_integrator_with_constant_disturbance() -> None:
    # x'' = a + b0 u with a = 3: z1 -> x, z2 -> x', z3 -> a
    h, b0, a = 0.001, 2.0, 3.0
    eso = ExtendedStateObserver(
        [(100.0, 0.9, 0.1), (300.0, 0.5, 0.1), (1000.0, 0.25, 0.1)], b0=b0, h=h
    )
    x, v, u = 0.0, 0.0, 0.0
    for k in range(10000):
        z = eso.step(x, u)
        u = math.sin(k * h)
        v += h * (a + b0 * u)
        x += h * v
    assert z[0] == pytest.approx(x, abs=0.01)
    assert z[1] == pytest.approx(v, abs=0.05)
    assert z[2] == pytest.approx(a, abs=0.1)
    assert eso.order == 2
