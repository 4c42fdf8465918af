"""Ownership of the robot: one controller session at a time, each with a fresh plant.

A plant server (socket or CAN) holds one :class:`PlantServerCore`. A controller
opens a session (the hello of its protocol) and gets a :class:`ServoSession` on a
plant freshly built from the scenario's plant half and reset to its start pose,
so every connection starts from the same state; a second controller is refused
with :class:`BusyError` while the first holds the robot. Closing the session (the
client says goodbye, its link drops, or the server stops) stops the robot and
frees it.

The physics step is chosen per session so that the periods the session advances
by are whole numbers of steps: the lockstep period the client asks for, or the
server's servo period in real time (``drivers.sim.physics_step_for``).
"""

from __future__ import annotations

import dataclasses
import math
import threading
from dataclasses import dataclass
from pathlib import Path

from drivers.sim import physics_step_for, plant_config_from_scenario
from hil_bench.errors import BusyError, ConfigError, LifecycleError
from hil_bench.plant import Plant
from hil_bench.plant.config import RenderMode
from hil_bench.scenarios.schema import Scenario
from hil_bench.server.session import ServoSession


@dataclass(frozen=True, slots=True)
class SessionOptions:
    """What a controller asks for when it opens a session.

    Attributes:
        lockstep: plant time moves only when the client steps it.
        period_s: the lockstep period, s (required in lockstep).
        render_mode: the plant's observation mode: "analytic" (features projected, the
            default) or "rendered" (the server streams rendered frames to a camera client).
    """

    lockstep: bool = False
    period_s: float | None = None
    render_mode: RenderMode = "analytic"


class PlantServerCore:
    """The robot a plant server offers, to one controller at a time.

    Args:
        scenario: its plant half (robot, camera, target, noise) and run seed are used.
        base_dir: folder for relative paths in the scenario.
        servo_period_s: the real-time servo cycle, s (Adept V+: 16 ms).
        watchdog_s: watchdog time, s (default 3 servo cycles).
        max_accel_mm_s2: acceleration limit, mm/s^2.
    """

    def __init__(
        self,
        scenario: Scenario,
        *,
        base_dir: Path | None = None,
        servo_period_s: float | None = None,
        watchdog_s: float | None = None,
        max_accel_mm_s2: float = 10_000.0,
    ) -> None:
        self.scenario = scenario
        self.base_dir = base_dir
        self.servo_period_s = (
            1.0 / scenario.plant.servo_rate_hz if servo_period_s is None else servo_period_s
        )
        if not (math.isfinite(self.servo_period_s) and self.servo_period_s > 0.0):
            raise ConfigError(f"servo_period_s = {self.servo_period_s!r}: must be > 0")
        self.watchdog_s = watchdog_s
        self.max_accel_mm_s2 = max_accel_mm_s2
        #: held by whoever touches the session: the transport's handlers and the servo loop
        self.lock = threading.RLock()
        self.holder: str | None = None
        self.options = SessionOptions()
        self._session: ServoSession | None = None
        #: sessions refused because another controller held the robot
        self.refused_sessions = 0

    def open_session(self, client: str, options: SessionOptions) -> ServoSession:
        """Give ``client`` the robot on a fresh plant; :class:`BusyError` if it is held."""
        if self.holder is not None:
            self.refused_sessions += 1
            raise BusyError(
                f"the robot is held by another controller ({self.holder}); "
                "only one controller may command it at a time"
            )
        if options.lockstep:
            if options.period_s is None or not (
                math.isfinite(options.period_s) and options.period_s > 0.0
            ):
                raise ConfigError("a lockstep session needs a period_s > 0")
            period_s = options.period_s
        else:
            period_s = self.servo_period_s
        config = plant_config_from_scenario(self.scenario, self.base_dir)
        config = dataclasses.replace(
            config,
            physics_step_s=physics_step_for(period_s, self.scenario.plant.physics_step_s),
            render_mode=options.render_mode,
        )
        plant = Plant(config)
        plant.reset_hand_px(self.scenario.plant.hand_start_px)
        self._session = ServoSession(
            plant,
            servo_period_s=self.servo_period_s,
            watchdog_s=self.watchdog_s,
            max_accel_mm_s2=self.max_accel_mm_s2,
        )
        self.holder = client
        self.options = options
        return self._session

    @property
    def realtime_session(self) -> ServoSession | None:
        """The open session if it runs in real time (the servo loop advances it), else None."""
        if self._session is not None and not self.options.lockstep:
            return self._session
        return None

    def session(self, client: str) -> ServoSession:
        """The session of ``client``; refused if it does not hold the robot."""
        if self._session is None or self.holder != client:
            raise LifecycleError(f"{client} holds no session (say hello first)")
        return self._session

    def close_session(self, client: str) -> None:
        """Stop the robot and free it (idempotent; a client that holds nothing is ignored)."""
        if self.holder != client or self._session is None:
            return
        session = self._session
        session.disable("the controller closed its session")
        session.plant.close()
        self._session = None
        self.holder = None

    def close(self) -> None:
        """Stop and free whatever session is open."""
        if self.holder is not None:
            self.close_session(self.holder)
