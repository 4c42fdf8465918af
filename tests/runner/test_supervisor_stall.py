"""The stall rule on synthetic ticks: a net command that does not move the hand stops the
run; a command that only jitters about a hand already at its target does not."""

from __future__ import annotations

import pytest

from drivers.types import Observation
from hil_bench.controllers.adrc_law import AdrcLaw
from hil_bench.controllers.pairing import AxisPairing
from hil_bench.runner.controller import EyeHandController
from hil_bench.runner.run import controller_params
from hil_bench.runner.supervisor import Supervisor
from hil_bench.runtime.loop import RunStopped, Tick
from hil_bench.scenarios import load_scenario
from hil_bench.scenarios.judging import SuperviseSpec
from hil_bench.types import Vector3

PERIOD_S = 0.02
SCENARIO, _ = load_scenario("paper-static")


class Scripted(EyeHandController):
    """A controller whose controls follow a script, tick by tick."""

    def __init__(self, controls: list[tuple[float, float]]) -> None:
        super().__init__(AdrcLaw(controller_params(SCENARIO), PERIOD_S), PERIOD_S, AxisPairing())
        self.controls = controls

    def control(self, obs: Observation, tick: Tick) -> Vector3:
        self.held = False
        self.last_velocity_mm_s = self.pairing.to_robot_velocity_mm_s(*self.controls[tick.index])
        return self.last_velocity_mm_s


def _run(controls: list[tuple[float, float]], hand_px: tuple[float, float]) -> None:
    supervisor = Supervisor(SuperviseSpec(), Scripted(controls), PERIOD_S)
    for index in range(len(controls)):
        tick = Tick(index, index, index * PERIOD_S, PERIOD_S, PERIOD_S)
        obs = Observation(index, index * PERIOD_S, hand_px, (100.0, 50.0))
        supervisor.stop(obs, tick)
        supervisor.control(obs, tick)


def test_a_steady_command_that_does_not_move_the_hand_is_a_stalled_hand() -> None:
    with pytest.raises(RunStopped, match="commanded a net 40 mm/s") as info:
        _run([(40.0, 0.0)] * 200, hand_px=(0.0, 0.0))
    assert info.value.reason == "hand_stalled"


def test_a_command_jittering_about_a_hand_at_its_target_is_not_a_stall() -> None:
    jitter = [(30.0, -25.0) if i % 2 else (-30.0, 25.0) for i in range(200)]
    _run(jitter, hand_px=(100.5, 49.5))  # no stop: its net command is zero
