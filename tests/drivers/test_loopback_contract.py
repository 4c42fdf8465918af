"""The loopback driver meets the driver contract, and the contract catches broken drivers."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from numpy.testing import assert_allclose

from drivers.base import Driver
from drivers.contract import CHECKS, ContractOptions, assert_well_formed, check_driver
from drivers.loopback import LoopbackDriver
from drivers.types import Command, Observation, RobotState
from hil_bench.errors import ConfigError
from hil_bench.types import RobotStatus

J = ((0.8, 0.1, 0.05), (-0.1, 0.6, 0.05))
H_S = 0.02


def test_loopback_meets_the_contract() -> None:
    check_driver(LoopbackDriver)


def test_loopback_with_noise_and_frames_meets_the_contract() -> None:
    check_driver(lambda: LoopbackDriver(noise_px=5.0, seed=1, frame_shape_hw=(4, 6)))


@pytest.mark.parametrize("check", CHECKS, ids=lambda c: c.__name__)
def test_each_contract_rule_on_loopback(check: Callable[..., None]) -> None:
    check(LoopbackDriver, ContractOptions(period_s=0.01))


class _NeverApplies(LoopbackDriver):
    def _write(self, cmd: Command) -> None:  # drops every command
        pass


class _KeepsMoving(LoopbackDriver):
    def _deactivate(self) -> None:  # forgets to stop
        pass


class _RepeatsNothing(Driver):
    """Reports no robot state at all."""

    def _read(self) -> Observation:
        return Observation(0, 0.0, (0.0, 0.0), None)

    def _write(self, cmd: Command) -> None:
        pass


@pytest.mark.parametrize(
    ("factory", "rule"),
    [
        (_NeverApplies, "command applied"),
        (_KeepsMoving, "deactivate stops"),
        (_RepeatsNothing, "well-formed"),
    ],
)
def test_the_contract_catches_broken_drivers(factory: Callable[[], Driver], rule: str) -> None:
    with pytest.raises(AssertionError, match=rule):
        check_driver(factory)


def test_assert_well_formed_rejects_bad_frames_and_states() -> None:
    state = RobotState((0.0, 0.0, 0.0), (), RobotStatus.POWERED, -1, float("nan"))
    assert_well_formed(Observation(0, 0.0, (1.0, 2.0), None, robot_state=state))
    bad_frame = np.zeros((4, 4), dtype=np.uint8)
    with pytest.raises(AssertionError, match="frame"):
        assert_well_formed(Observation(0, 0.0, (1.0, 2.0), None, bad_frame, state))
    with pytest.raises(AssertionError, match="hand_px"):
        assert_well_formed(Observation(0, 0.0, (float("inf"), 2.0), None, robot_state=state))


def test_commands_move_the_hand_by_h_j_u_and_are_mirrored() -> None:
    u = (10.0, -5.0, 2.0)
    with LoopbackDriver(jacobian_px_per_mm=J, hand_px=(1.0, 2.0)) as d:
        d.write(Command(0, u, 0.0))
        for _ in range(50):
            d.advance(H_S)
        obs = d.read()
    expected = np.array([1.0, 2.0]) + 50 * H_S * (np.array(J) @ np.array(u))
    assert obs.hand_px is not None
    assert_allclose(obs.hand_px, expected, rtol=0, atol=1e-9)
    assert obs.robot_state is not None
    assert obs.truth is not None
    assert_allclose(obs.robot_state.hand_mm, 50 * H_S * np.array(u), atol=1e-9)
    assert obs.robot_state.last_applied_seq == 0
    assert obs.robot_state.last_applied_stamp_s == 0.0
    assert obs.truth.applied_velocity_mm_s == u
    assert obs.stamp_s == pytest.approx(50 * H_S, abs=1e-12)
    assert obs.robot_state.status == RobotStatus.POWERED | RobotStatus.ENABLED


def test_a_command_is_applied_from_the_next_advance_and_stamped_with_plant_time() -> None:
    with LoopbackDriver() as d:
        d.advance(H_S)
        d.write(Command(4, (1.0, 0.0, 0.0), 0.0))
        assert d.read().robot_state.last_applied_seq == -1  # type: ignore[union-attr]
        d.advance(H_S)
        state = d.read().robot_state
    assert state is not None
    assert state.last_applied_seq == 4
    assert state.last_applied_stamp_s == pytest.approx(H_S)


def test_disturbance_drifts_the_hand_without_commands() -> None:
    with LoopbackDriver(disturbance_px_s=(3.0, -1.0), hand_px=(0.0, 0.0)) as d:
        for _ in range(10):
            d.advance(0.1)
        assert_allclose(d.read().hand_px, (3.0, -1.0), atol=1e-9)  # type: ignore[arg-type]


def test_noise_is_bounded_and_repeats_for_a_seed() -> None:
    def samples(seed: int) -> list[tuple[float, float]]:
        with LoopbackDriver(noise_px=5.0, seed=seed) as d:
            return [d.read().hand_px for _ in range(200)]  # type: ignore[misc]

    a, b, c = samples(7), samples(7), samples(8)
    assert a == b
    assert a != c
    assert np.max(np.abs(np.array(a))) <= 5.0
    assert np.std(np.array(a)) > 1.0


def test_a_target_path_moves_the_target_with_plant_time() -> None:
    with LoopbackDriver(target_path=lambda t: (100.0 * t, -t)) as d:
        d.advance(0.5)
        assert d.read().target_px == (50.0, -0.5)


def test_frames_are_black_uint8_images_of_the_given_shape() -> None:
    with LoopbackDriver(frame_shape_hw=(3, 5)) as d:
        frame = d.read().frame
    assert frame is not None
    assert frame.shape == (3, 5, 3)
    assert frame.dtype == np.uint8
    assert not frame.any()


@pytest.mark.parametrize(
    "kwargs",
    [
        {"jacobian_px_per_mm": ((1.0, 0.0), (0.0, 1.0))},
        {"jacobian_px_per_mm": ((float("nan"), 0.0, 0.0), (0.0, 1.0, 0.0))},
        {"hand_px": (0.0, float("inf"))},
        {"hand_mm": (0.0, 0.0)},
        {"noise_px": -1.0},
        {"frame_shape_hw": (0, 4)},
    ],
)
def test_bad_parameters_are_config_errors(kwargs: dict[str, object]) -> None:
    with pytest.raises(ConfigError):
        LoopbackDriver(**kwargs)  # type: ignore[arg-type]


def test_loopback_is_a_lockstep_driver() -> None:
    assert LoopbackDriver().lockstep
