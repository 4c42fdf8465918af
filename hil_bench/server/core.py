"""Ownership of the robot: one controller session at a time, each with a fresh plant.

A plant service (the in-process ``sim`` driver, the socket server, the CAN node)
holds one :class:`PlantServerCore`. A controller opens a session (the hello of its
protocol) and gets a :class:`ServoSession` on a plant freshly built from the
:class:`~hil_bench.plant.PlantConfig` and reset to its start pose, so every
session starts from the same state; a second controller is refused with
:class:`BusyError` while the first holds the robot. Closing the session (the
client says goodbye, its link drops, or the server stops) stops the robot and
frees it.

The physics step is chosen per session so that the periods the session advances
by are whole numbers of steps: the lockstep period the client asks for, or the
servo period in real time (:func:`hil_bench.plant.config.physics_step_for`).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import threading
from dataclasses import dataclass

from hil_bench.errors import BusyError, ConfigError, LifecycleError
from hil_bench.plant import Plant, PlantConfig
from hil_bench.plant.config import RenderMode, physics_step_for
from hil_bench.server.observer import ObservedSession, PlantObserver
from hil_bench.server.session import ServoSession
from hil_bench.types import PixelXY

__all__ = ["PlantServerCore", "ServiceConfig", "SessionOptions"]


@dataclass(frozen=True, slots=True)
class ServiceConfig:
    """How the plant behaves as a robot controller, whatever the transport.

    Attributes:
        servo_period_s: the real-time servo (trajectory) cycle, s (Adept V+: 16 ms).
        watchdog_s: longest plant time without a valid command while enabled, s
            (None: three servo cycles).
        max_accel_mm_s2: acceleration limit of the hand, mm/s^2.
    """

    servo_period_s: float = 0.016
    watchdog_s: float | None = None
    max_accel_mm_s2: float = 10_000.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.servo_period_s) and self.servo_period_s > 0.0):
            raise ConfigError(f"servo_period_s = {self.servo_period_s!r}: must be > 0")
        if self.watchdog_s is not None and not (
            math.isfinite(self.watchdog_s) and self.watchdog_s > 0.0
        ):
            raise ConfigError(f"watchdog_s = {self.watchdog_s!r}: must be > 0")
        if not (math.isfinite(self.max_accel_mm_s2) and self.max_accel_mm_s2 > 0.0):
            raise ConfigError(f"max_accel_mm_s2 = {self.max_accel_mm_s2!r}: must be > 0")


@dataclass(frozen=True, slots=True)
class SessionOptions:
    """What a controller asks for when it opens a session.

    Attributes:
        lockstep: plant time moves only when the client steps it.
        period_s: the lockstep period, s (required in lockstep).
        features: how samples measure the hand and target: "analytic" (projected,
            the default) or "rendered" (rendered and detected).
    """

    lockstep: bool = False
    period_s: float | None = None
    features: RenderMode = "analytic"


class PlantServerCore:
    """The robot a plant service offers, to one controller at a time.

    Args:
        plant: the plant (its ``physics_step_s`` is the longest physics step).
        service: the robot-controller behaviour (servo cycle, watchdog, limits).
        hand_start_px: where each session puts the hand in the image, px.

    With an :attr:`observer` (a recording of the plant side), each session is an
    :class:`~hil_bench.server.observer.ObservedSession` that tells it what the plant did.
    """

    def __init__(
        self,
        plant: PlantConfig,
        service: ServiceConfig | None = None,
        *,
        hand_start_px: PixelXY = (0.0, 0.0),
    ) -> None:
        self.plant_config = plant
        self.service = service if service is not None else ServiceConfig()
        self.servo_period_s = self.service.servo_period_s
        self.hand_start_px = (float(hand_start_px[0]), float(hand_start_px[1]))
        #: held by whoever touches the session: the transport's handlers and the servo loop
        self.lock = threading.RLock()
        self.holder: str | None = None
        self.options = SessionOptions()
        self._session: ServoSession | None = None
        #: sessions refused because another controller held the robot
        self.refused_sessions = 0
        #: told each session's reports and commands (``hil-bench plant --record``), or None
        self.observer: PlantObserver | None = None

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
        config = dataclasses.replace(
            self.plant_config,
            physics_step_s=physics_step_for(period_s, self.plant_config.physics_step_s),
            render_mode=options.features,
        )
        plant = Plant(config)
        try:
            plant.reset_hand_px(self.hand_start_px)
            service = self.service
            observer = self.observer
            session_of = (
                ServoSession
                if observer is None
                else functools.partial(ObservedSession, observer=observer)
            )
            self._session = session_of(
                plant,
                servo_period_s=service.servo_period_s,
                watchdog_s=service.watchdog_s,
                max_accel_mm_s2=service.max_accel_mm_s2,
                features=options.features,
            )
            if observer is not None:
                observer.session_opened(client, options, plant.time_s)
        except BaseException:
            plant.close()
            raise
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
        if self.observer is not None:
            self.observer.session_closed(client, session.plant.time_s)
        session.plant.close()
        self._session = None
        self.holder = None

    def close(self) -> None:
        """Stop and free whatever session is open."""
        if self.holder is not None:
            self.close_session(self.holder)
