"""The direction probe on a synthetic linear camera: what it measures, picks and refuses."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hil_bench.controllers.pairing import pairing_from_jacobian
from hil_bench.controllers.probe import DirectionProbe, ProbeError, ProbePlan

PERIOD_S = 0.02


def _rotation_px_per_mm(deg: float, gain: float = 0.7, mirrored: bool = False) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    a = gain * np.array([[c, -s, 0.0], [s, c, 0.0]])
    if mirrored:
        a[0] = -a[0]
    return a


def _run(
    jacobian: np.ndarray,
    plan: ProbePlan | None = None,
    noise_px: float = 5.0 / 3.0,
    seed: int = 3,
    visible: bool = True,
) -> DirectionProbe:
    """The probe against a hand whose image is ``p0 + J @ W`` plus clipped noise."""
    rng = np.random.default_rng(seed)
    probe = DirectionProbe(PERIOD_S, plan)
    w = np.zeros(3)
    p0 = np.array([-40.0, 25.0])
    velocity = (0.0, 0.0, 0.0)
    for _ in range(10_000):
        p = p0 + jacobian @ w + np.clip(rng.normal(0.0, noise_px, 2), -5.0, 5.0)
        command = probe.command((float(p[0]), float(p[1])) if visible else None)
        if command is None:
            return probe
        velocity = command
        w = w + np.asarray(velocity) * PERIOD_S  # the move happens over the tick
    raise AssertionError("the probe never ended")


@pytest.mark.parametrize("deg", [0.0, 30.0, 90.0, 160.0, 180.0, 270.0, 300.0])
def test_the_probe_measures_the_response_and_pairs_as_the_true_jacobian(deg: float) -> None:
    jacobian = _rotation_px_per_mm(deg)
    exact = np.array(_run(jacobian, noise_px=0.0).result().response_px_per_mm)
    np.testing.assert_allclose(exact, jacobian[:, :2], atol=1e-9)
    result = _run(jacobian).result()
    measured = np.array(result.response_px_per_mm)
    # with 5/3 px of noise a column's estimate has a standard deviation of
    # 5/3 * sqrt(6 / 4) / 40 = 0.05 px/mm (four samples a rest, 2 x 20 mm): 3 sigma
    np.testing.assert_allclose(measured, jacobian[:, :2], atol=0.15)
    assert result.pairing() == pairing_from_jacobian(jacobian)
    assert 1.0 < result.noise_px < 2.0  # the clipped 5/3 px noise, seen at rest


def test_a_mirrored_image_is_paired_with_the_sign_it_needs() -> None:
    jacobian = _rotation_px_per_mm(0.0, mirrored=True)
    pairing = _run(jacobian).result().pairing()
    assert pairing.names() == ("-x", "+y")


def test_near_45_degrees_a_pairing_is_refused_and_a_decoupling_separates_the_axes() -> None:
    jacobian = _rotation_px_per_mm(45.0)
    result = _run(jacobian).result()
    with pytest.raises(ProbeError, match="coupling") as info:
        result.pairing()
    assert info.value.reason == "coupled"
    decoupling = result.decoupling()
    # the true image response to each control: one axis each, the same positive gain
    response = jacobian[:, :2] @ decoupling.matrix
    np.testing.assert_allclose(response, decoupling.gain * np.eye(2), atol=0.15)
    assert decoupling.gain == pytest.approx(0.7, rel=0.15)
    u = (12.0, -5.0)
    assert decoupling.to_controller_mm_s(decoupling.to_robot_velocity_mm_s(*u)) == pytest.approx(u)


def test_the_probe_refuses_when_the_hand_is_not_seen() -> None:
    with pytest.raises(ProbeError, match="hand is not seen") as info:
        _run(_rotation_px_per_mm(0.0), visible=False)
    assert info.value.reason == "hand_not_seen"


def test_frames_that_lag_the_moves_beyond_the_settle_ticks_are_refused_as_not_at_rest() -> None:
    jacobian = _rotation_px_per_mm(0.0)
    rng = np.random.default_rng(5)
    probe = DirectionProbe(PERIOD_S, ProbePlan(settle_ticks=2))
    w, seen = np.zeros(3), [np.zeros(3)] * 6  # the camera shows the hand 6 ticks late
    while (command := probe.command(_noisy(jacobian @ seen[0], rng))) is not None:
        w = w + np.asarray(command) * PERIOD_S
        seen = [*seen[1:], w]
    with pytest.raises(ProbeError, match="settle_ticks = 2") as info:
        probe.result()
    assert info.value.reason == "not_at_rest"
    # with the rests settling longer than the lag, the same camera is measured
    probe = DirectionProbe(PERIOD_S, ProbePlan(settle_ticks=6))
    w, seen = np.zeros(3), [np.zeros(3)] * 6
    while (command := probe.command(_noisy(jacobian @ seen[0], rng))) is not None:
        w = w + np.asarray(command) * PERIOD_S
        seen = [*seen[1:], w]
    np.testing.assert_allclose(probe.result().response_px_per_mm, jacobian[:, :2], atol=0.15)


def _noisy(p_px: np.ndarray, rng: np.random.Generator) -> tuple[float, float]:
    noisy = p_px + np.clip(rng.normal(0.0, 5.0 / 3.0, 2), -5.0, 5.0)
    return float(noisy[0]), float(noisy[1])


def test_the_probe_takes_the_ticks_it_says() -> None:
    probe = _run(_rotation_px_per_mm(0.0))
    assert probe.ticks == probe.total_ticks == 65  # 9 + 4 x (5 + 9) at the defaults
    assert len(probe.trace) == probe.ticks


def test_the_probe_refuses_a_step_the_noise_swamps() -> None:
    probe = _run(_rotation_px_per_mm(0.0), ProbePlan(step_mm=0.5))
    with pytest.raises(ProbeError, match="below") as info:
        probe.result()
    assert info.value.reason == "below_noise"


def test_the_probe_refuses_robot_axes_that_move_the_hand_along_one_image_line() -> None:
    jacobian = np.array([[0.7, 0.68, 0.0], [0.2, 0.21, 0.0]])
    with pytest.raises(ProbeError, match="nearly the same image direction") as info:
        _run(jacobian, noise_px=0.0).result()
    assert info.value.reason == "near_singular"


def test_a_probe_moves_exactly_its_step_along_each_axis_and_back() -> None:
    probe = DirectionProbe(PERIOD_S, ProbePlan(step_mm=20.0, speed_mm_s=200.0))
    probe_moves = _run(np.zeros((2, 3)) + np.array([[0.7, 0.0, 0], [0.0, 0.7, 0]]))
    travelled = np.zeros(3)
    peak = np.zeros(3)
    for velocity, _ in probe_moves.trace:
        travelled += np.asarray(velocity) * PERIOD_S
        peak = np.maximum(peak, np.abs(travelled))
    np.testing.assert_allclose(travelled, 0.0, atol=1e-9)  # back where it started
    np.testing.assert_allclose(peak, [20.0, 20.0, 0.0])
    assert probe.speed_mm_s == pytest.approx(200.0)
