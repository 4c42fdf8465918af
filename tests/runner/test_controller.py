"""The run's controller stage: ADRC + pairing + the stale policy for bad or repeated data."""

from __future__ import annotations

import pytest
from numpy.testing import assert_allclose

from drivers.types import Observation, PixelXY, Truth
from hil_bench.adrc import ControllerParams, ImageSpaceADRC
from hil_bench.adrc.presets import controller_preset
from hil_bench.controllers import AxisPairing
from hil_bench.controllers.adrc_law import AdrcLaw
from hil_bench.errors import ConfigError
from hil_bench.runner.controller import EyeHandController, StalePolicy
from hil_bench.runtime.loop import Tick

H = 0.02
HAND: PixelXY = (0.0, 0.0)
TARGET: PixelXY = (200.0, -100.0)
# image x -> +robot y, image y -> -robot x (the "paper" camera's default pairing)
PAPER = AxisPairing(x_axis=1, x_sign=1, y_axis=0, y_sign=-1)


def _params() -> ControllerParams:
    return controller_preset("table1")


def _tick(index: int) -> Tick:
    return Tick(index, index, index * H, H, H)


def _obs(seq: int, hand: PixelXY | None = HAND, target: PixelXY | None = TARGET) -> Observation:
    return Observation(seq=seq, stamp_s=seq * H, hand_px=hand, target_px=target)


def _controller(
    policy: StalePolicy = "zero", pairing: AxisPairing | None = None
) -> EyeHandController:
    return EyeHandController(AdrcLaw(_params(), H), H, pairing or AxisPairing(), policy)


def test_a_bad_stale_policy_is_refused() -> None:
    with pytest.raises(ConfigError, match=r"stale_policy = 'freeze'.*'zero' or 'hold'"):
        EyeHandController(AdrcLaw(_params(), H), H, AxisPairing(), "freeze")  # type: ignore[arg-type]


def test_a_good_observation_steps_the_adrc_and_the_pairing_maps_u_to_the_velocity() -> None:
    controller = _controller(pairing=PAPER)
    reference = ImageSpaceADRC(_params(), H)
    for k in range(5):
        hand = (3.0 * k, -1.5 * k)
        velocity = controller.control(_obs(k, hand=hand), _tick(k))
        u_x, u_y = reference.step(TARGET, hand)
        assert controller.u_mm_s == (u_x, u_y)
        # U[y] = +u_x, U[x] = -u_y, U[z] = 0
        assert velocity == (-u_y, u_x, 0.0)
        assert controller.last_velocity_mm_s == velocity
        assert controller.held is False
    assert controller.held_ticks == 0
    assert controller.stale_ticks == 0
    assert abs(controller.u_mm_s[0]) > 1.0  # the hand is far from the target: it moves


@pytest.mark.parametrize(
    ("hand", "target"), [(None, TARGET), (HAND, None), (None, None)], ids=["hand", "target", "both"]
)
def test_a_missing_feature_under_zero_sends_zero_and_tells_the_eso_zero_was_applied(
    hand: PixelXY | None, target: PixelXY | None
) -> None:
    controller = _controller("zero")
    moving = controller.control(_obs(0), _tick(0))
    assert any(abs(v) > 1.0 for v in moving)
    x1_before, z1_before = controller.law.adrc.x.x1, controller.law.adrc.x.z1

    velocity = controller.control(_obs(1, hand=hand, target=target), _tick(1))

    assert velocity == (0.0, 0.0, 0.0)
    assert controller.u_mm_s == (0.0, 0.0)
    assert controller.held is True
    assert controller.held_ticks == 1
    assert controller.stale is False
    assert controller.stale_ticks == 0
    # the ADRC was not stepped ...
    assert (controller.law.adrc.x.x1, controller.law.adrc.x.z1) == (x1_before, z1_before)
    # ... and its ESO will integrate the zero that was applied, not the last output
    assert (controller.law.adrc.x.u, controller.law.adrc.y.u) == (0.0, 0.0)


def test_after_a_zeroed_tick_the_next_step_is_the_one_of_an_adrc_fed_zero() -> None:
    controller = _controller("zero")
    reference = ImageSpaceADRC(_params(), H)
    controller.control(_obs(0), _tick(0))
    reference.step(TARGET, HAND)
    controller.control(_obs(1, target=None), _tick(1))
    reference.set_applied((0.0, 0.0))
    after = controller.control(_obs(2, hand=(1.0, -0.5)), _tick(2))
    assert controller.u_mm_s == reference.step(TARGET, (1.0, -0.5))
    assert controller.held is False
    assert after == AxisPairing().to_robot_velocity_mm_s(*controller.u_mm_s)


def test_a_missing_target_under_hold_sends_the_last_velocity_again() -> None:
    controller = _controller("hold", pairing=PAPER)
    moving = controller.control(_obs(0), _tick(0))
    u_before = controller.u_mm_s
    applied_before = (controller.law.adrc.x.u, controller.law.adrc.y.u)

    held = [controller.control(_obs(k, target=None), _tick(k)) for k in (1, 2, 3)]

    assert held == [moving] * 3
    assert controller.u_mm_s == u_before
    assert (
        controller.law.adrc.x.u,
        controller.law.adrc.y.u,
    ) == applied_before  # still being applied
    assert controller.held is True
    assert controller.held_ticks == 3


def test_hold_before_any_good_observation_sends_zero() -> None:
    controller = _controller("hold")
    assert controller.control(_obs(0, hand=None), _tick(0)) == (0.0, 0.0, 0.0)
    assert controller.held_ticks == 1


@pytest.mark.parametrize("policy", ["zero", "hold"])
def test_a_repeated_seq_counts_as_stale_and_holds(policy: StalePolicy) -> None:
    controller = _controller(policy)
    first = controller.control(_obs(5), _tick(0))
    x1_before = controller.law.adrc.x.x1

    again = controller.control(_obs(5, hand=(50.0, -20.0)), _tick(1))  # same seq, new data

    assert controller.stale is True
    assert controller.held is True
    assert controller.stale_ticks == 1
    assert controller.held_ticks == 1
    assert controller.law.adrc.x.x1 == x1_before  # the new-looking data was not used
    assert again == ((0.0, 0.0, 0.0) if policy == "zero" else first)


def test_an_older_seq_is_stale_and_a_newer_one_steps_again() -> None:
    controller = _controller()
    controller.control(_obs(10), _tick(0))
    controller.control(_obs(7), _tick(1))  # out of order
    assert controller.stale is True
    controller.control(_obs(10), _tick(2))  # still not above the newest seen (10)
    assert controller.stale is True
    controller.control(_obs(11), _tick(3))
    assert controller.stale is False
    assert controller.held is False
    assert controller.stale_ticks == 2
    assert controller.held_ticks == 2


def test_a_stale_tick_with_a_missing_feature_is_held_once() -> None:
    controller = _controller()
    controller.control(_obs(0), _tick(0))
    controller.control(_obs(0, target=None), _tick(1))
    assert (controller.stale_ticks, controller.held_ticks) == (1, 1)


def test_a_missing_feature_does_not_consume_the_seq() -> None:
    controller = _controller()
    controller.control(_obs(0, hand=None), _tick(0))
    controller.control(_obs(1), _tick(1))
    assert controller.stale is False
    assert controller.held is False


def test_the_controller_ignores_the_ground_truth() -> None:
    truth = Truth((999.0, 999.0), ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)), (0.0, 0.0, 0.0), (5.0, 5.0))
    plain, told = _controller(), _controller()
    for k in range(4):
        hand = (2.0 * k, -k)
        a = plain.control(_obs(k, hand=hand), _tick(k))
        b = told.control(
            Observation(seq=k, stamp_s=k * H, hand_px=hand, target_px=TARGET, truth=truth),
            _tick(k),
        )
        assert_allclose(a, b, rtol=0.0, atol=0.0)
