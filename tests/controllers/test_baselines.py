"""The baselines on synthetic plants: what each estimates and how each closes the loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hil_bench.controllers.ibvs import (
    BroydenLaw,
    BroydenParams,
    IbvsParams,
    KalmanJacobianLaw,
    KalmanParams,
    TrueJacobianLaw,
)
from hil_bench.controllers.kinds import law_params
from hil_bench.controllers.ladrc import LinearAdrcLaw, LinearAdrcParams
from hil_bench.controllers.law import LawStart
from hil_bench.controllers.pairing import AxisPairing
from hil_bench.controllers.pid import PidLaw, PidParams
from hil_bench.errors import ConfigError

H = 0.02
TRUE_J = np.array([[0.713, 0.10, 0.0], [-0.08, 0.83, 0.0]])  # px/mm, a slightly turned camera


def _start(response: np.ndarray | None = None) -> LawStart:
    return LawStart(H, AxisPairing(), (0, 1), response_px_per_mm=response)


def _first_order_step(law_step, ticks: int, disturbance_px_s: float) -> np.ndarray:  # type: ignore[no-untyped-def]
    """y' = 0.8 u + d on image x; the law's u from (r, y) each tick; y per tick."""
    y, u, ys = 0.0, 0.0, []
    for _ in range(ticks):
        u = law_step(100.0, y, u)
        y += H * (0.8 * u + disturbance_px_s)
        ys.append(y)
    return np.array(ys)


def _settle_s(ys: np.ndarray, r: float = 100.0) -> float:
    outside = np.flatnonzero(np.abs(ys - r) > 0.02 * r)
    return (outside[-1] + 1) * H if outside.size else 0.0


def test_the_linear_adrc_closes_the_loop_at_its_bandwidth_as_pyadrc_does() -> None:
    pyadrc = pytest.importorskip("pyadrc")
    params = LinearAdrcParams(omega_c_rad_s=2.0, k_eso=5.0, b0_px_per_mm=0.8, u_max_mm_s=300.0)
    law = LinearAdrcLaw(params)
    law.start(_start())

    def ours(r: float, y: float, u: float) -> float:
        return law.step((r, 0.0), (y, 0.0))[0]

    reference = pyadrc.StateSpace(1, H, 0.8, 2.0, 5.0, m_lim=(-300.0, 300.0))

    def theirs(r: float, y: float, u: float) -> float:
        return float(reference(y, u, r))

    mine, pyadrc_ys = (_first_order_step(f, 400, 20.0) for f in (ours, theirs))
    # both reject the constant 20 px/s disturbance and settle in about 4 / omega_c = 2 s
    assert abs(mine[-1] - 100.0) < 0.5
    assert abs(pyadrc_ys[-1] - 100.0) < 0.5
    assert _settle_s(mine) == pytest.approx(_settle_s(pyadrc_ys), rel=0.15)
    assert 1.5 < _settle_s(mine) < 3.0


def test_a_dropped_frame_does_not_bias_the_linear_adrc_observer() -> None:
    # y' = 0.8 u, no disturbance; every third frame missing (the zero stale policy): the
    # ESO must predict over the gap with the control that ran, not book it as disturbance
    law = LinearAdrcLaw(LinearAdrcParams(omega_c_rad_s=2.0, b0_px_per_mm=0.8))
    law.start(_start())
    y, u, z2 = 0.0, 0.0, []
    for k in range(300):
        if k % 3 == 2:
            law.hold((0.0, 0.0, 0.0))
            u = 0.0
        else:
            u = law.step((100.0, 0.0), (y, 0.0))[0]
            z2.append(law.estimates()["eso_z2_x_px_s"])
        y += H * 0.8 * u
    assert abs(float(np.mean(z2[20:]))) < 0.5
    assert abs(y - 100.0) < 0.5


def test_the_pid_integral_does_not_wind_up_at_the_limit() -> None:
    law = PidLaw(PidParams(kp_mm_s_per_px=1.0, ki_mm_s2_per_px=2.0, u_max_mm_s=20.0))
    law.start(_start())
    for _ in range(200):  # far away: the output sits at its limit all the while
        law.step((1000.0, 0.0), (0.0, 0.0))
    assert law.at_limit
    # conditional integration: nothing integrated while saturated, so once the error is
    # small the output is the proportional term at once, not 4 s of stored integral
    u_x = law.step((0.5, 0.0), (0.0, 0.0))[0]
    assert u_x == pytest.approx(0.5)  # kp * e: the integral holds nothing
    assert not law.at_limit


def _track(law, ticks: int = 1500, seed: int = 4) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Close the loop on p = J w (+ noise) with a target going round a circle (a
    persistently exciting path); the relative error of J_hat per tick."""
    rng = np.random.default_rng(seed)
    w = np.zeros(3)
    errors = []
    for k in range(ticks):
        t = k * H
        target = (150.0 * math.sin(t / 1.5), 150.0 * math.cos(t / 1.5))
        p = TRUE_J @ w + np.clip(rng.normal(0.0, 5.0 / 3.0, 2), -5.0, 5.0)
        v = np.asarray(law.step(target, (float(p[0]), float(p[1])), tuple(w)))
        w = w + v * H
        errors.append(np.linalg.norm(law.j_hat - TRUE_J[:, :2]) / np.linalg.norm(TRUE_J[:, :2]))
    return np.array(errors)


# the probe's estimate off by 30 % and turned: what the estimators start from
_ROUGH = np.array([[0.5, -0.1, 0.0], [0.1, 1.1, 0.0]])


@pytest.mark.parametrize(
    ("law", "bound"),
    [
        (BroydenLaw(BroydenParams(gain_per_s=2.0), dynamic=True), 0.15),
        (KalmanJacobianLaw(KalmanParams(gain_per_s=2.0, process_noise=1e-6, p0=0.05)), 0.10),
    ],
    ids=["broyden_dynamic", "kalman"],
)
def test_on_an_exciting_path_the_jacobian_estimate_approaches_the_true_one(
    law: BroydenLaw | KalmanJacobianLaw, bound: float
) -> None:
    law.start(_start(_ROUGH))
    errors = _track(law)
    assert errors[0] > 0.3
    # from 40 % off to within the bound after 250 samples (5 s, half a turn), and it
    # stays there: Broyden's secants carry the image noise (forgetting 0.99 averages
    # about 100 of them), the Kalman filter weighs them by it
    assert errors[250:].max() < bound


def test_the_calibrated_reference_takes_the_true_jacobian_and_refuses_without_it() -> None:
    law = TrueJacobianLaw(IbvsParams(gain_per_s=1.0))
    law.start(_start(_ROUGH))
    velocity = law.step((100.0, 0.0), (0.0, 0.0), None, tuple(map(tuple, TRUE_J)))
    predicted = TRUE_J[:, :2] @ np.array(velocity[:2])
    np.testing.assert_allclose(predicted, [100.0, 0.0], atol=1e-9)  # straight at the target
    with pytest.raises(ConfigError, match="only a simulation gives"):
        law.step((100.0, 0.0), (0.0, 0.0), None, None)


def test_a_baseline_table_refuses_an_unknown_or_bad_gain_naming_it() -> None:
    with pytest.raises(ConfigError, match=r"controller\.pid\.kp: unknown parameter"):
        law_params("pid", {"kp": 1.0}, "controller.pid")
    with pytest.raises(ConfigError, match=r"controller\.broyden\.forgetting = 1.5"):
        law_params("broyden", {"forgetting": 1.5}, "controller.broyden")
    with pytest.raises(ConfigError, match="must be a number"):
        law_params("kalman", {"p0": "big"}, "controller.kalman")
