"""The sim driver: the PyBullet plant in-process, through the same plant service as a server.

The driver is an in-process client of :class:`~hil_bench.server.PlantServerCore`:
``configure`` opens a session (a fresh plant, the hand at its start pixel),
``activate``/``deactivate`` enable and disable it, ``write`` is a velocity
set-point, and ``read`` maps the session's one state record
(:class:`~hil_bench.server.PlantSample`) to an :class:`Observation`. So a run over
``sim`` has the same session rules, watchdog, velocity and acceleration limits and
state report as a run over ``socket`` or ``can`` (``docs/drivers.md``).

Two time modes:

* ``lockstep`` -- plant time moves only on :meth:`~drivers.base.Driver.advance`,
  by exactly one period per tick, holding the last set-point; as fast as the
  machine allows, deterministic for a seed. The watchdog runs in plant time.
* ``realtime`` -- plant time follows the wall clock: before each read and each
  write the session is advanced by the whole physics steps that elapsed since
  the driver was activated, under the set-point in force, so the loop's pacing
  (and its lateness) shows up in the plant as it would on a robot.

Observation modes (the plant config's ``render_mode``): ``analytic`` projects the
hand and target through the camera model; ``rendered`` renders a TinyRenderer
frame and detects both markers inside the plant service, like a smart camera
(option ``deliver_frames`` also passes the frame on). The seeded image noise is
added to the hand in both modes. A marker that is not visible gives ``hand_px``
and ``target_px`` of ``None``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable

from hil_bench.errors import ConfigError
from hil_bench.plant import PlantConfig
from hil_bench.server import (
    PlantSample,
    PlantServerCore,
    ServiceConfig,
    ServoSession,
    SessionOptions,
)
from hil_bench.types import PixelXY

from .base import Driver
from .context import DriverContext, check_timing
from .types import Command, Observation, RobotState, Truth
from .uri import DriverSpec

__all__ = ["SimDriver", "observation_from_sample"]

_CLIENT = "sim"
_OPTIONS = ("gui", "deliver_frames", "clock")


def observation_from_sample(seq: int, sample: PlantSample) -> Observation:
    """The :class:`Observation` (numbered ``seq``) of a plant service's sample."""
    # positional arguments in field order: this runs every tick
    return Observation(
        seq,
        sample.capture_time_s,
        sample.hand_px,
        sample.target_px,
        sample.frame,
        RobotState(
            sample.hand_mm,
            sample.joints,
            sample.status,
            sample.last_applied_seq,
            sample.last_applied_time_s,
        ),
        Truth(
            sample.hand_px_true,
            sample.jacobian_px_per_mm,
            sample.applied_velocity_mm_s,
            sample.target_px_true,
        ),
    )


class SimDriver(Driver):
    """The in-process PyBullet plant behind the plant service.

    Args:
        plant_config: the plant (``physics_step_s`` is the longest physics step).
        service: the plant service's servo cycle, watchdog and limits.
        hand_start_px: where the hand starts in the image, px.
        time_mode: ``"lockstep"`` or ``"realtime"``.
        period_s: the lockstep period, s (the controller's sampling period).
        clock: seconds from a monotonic clock (real-time mode), injectable.
        deliver_frames: rendered mode: also pass the frame in the observation.
        gui: open PyBullet's GUI instead of DIRECT (needs a display).
    """

    name = "sim"

    def __init__(
        self,
        plant_config: PlantConfig | None = None,
        service: ServiceConfig | None = None,
        *,
        hand_start_px: PixelXY = (0.0, 0.0),
        time_mode: str = "lockstep",
        period_s: float = 0.02,
        clock: Callable[[], float] = time.monotonic,
        deliver_frames: bool = False,
        gui: bool = False,
    ) -> None:
        super().__init__()
        check_timing(time_mode, period_s)
        config = plant_config if plant_config is not None else PlantConfig()
        if gui:
            config = dataclasses.replace(config, gui=True)
        self.plant_config = config
        self.hand_start_px = (float(hand_start_px[0]), float(hand_start_px[1]))
        self.time_mode = time_mode
        self.period_s = float(period_s)
        self._lockstep = time_mode == "lockstep"
        self._core = PlantServerCore(config, service, hand_start_px=self.hand_start_px)
        self._clock = clock
        self._with_frame = deliver_frames and config.render_mode == "rendered"
        self._session: ServoSession | None = None
        self._seq = -1
        self._t_activated = 0.0
        self._steps_done = 0
        self._running = False  # real time: the plant follows the wall clock while True

    @classmethod
    def from_spec(cls, spec: DriverSpec, context: DriverContext) -> SimDriver:
        """``sim`` or ``sim?time_mode=realtime``; the plant and its service from ``context``."""
        if spec.host is not None or spec.path:
            raise ConfigError(f"driver URI {spec.uri!r}: sim takes no address")
        time_mode: str = context.time_mode
        for key, value in spec.options.items():
            if key != "time_mode":
                raise ConfigError(f"driver URI {spec.uri!r}: unknown option {key!r}")
            time_mode = value
        context.refuse_unknown_options("sim", _OPTIONS)
        extra = dict(context.options)
        return cls(
            context.plant,
            context.service,
            hand_start_px=context.hand_start_px,
            time_mode=time_mode,
            period_s=context.period_s,
            **extra,  # type: ignore[arg-type]  # names checked above
        )

    @property
    def lockstep(self) -> bool:
        """True in lockstep mode."""
        return self._lockstep

    @property
    def camera_mode(self) -> str:
        """ "in-process render" (rendered mode) or "analytic projection"."""
        rendered = self.plant_config.render_mode == "rendered"
        return "in-process render" if rendered else "analytic projection"

    @property
    def session(self) -> ServoSession:
        """The plant service's session (after ``configure``)."""
        if self._session is None:
            raise ConfigError("the sim driver is not configured")
        return self._session

    @property
    def core(self) -> PlantServerCore:
        """The in-process plant service."""
        return self._core

    # -- hooks -------------------------------------------------------------------------
    def _configure(self) -> None:
        options = SessionOptions(
            lockstep=self._lockstep,
            period_s=self.period_s if self._lockstep else None,
            features=self.plant_config.render_mode,
        )
        self._session = self._core.open_session(_CLIENT, options)

    def _activate(self) -> None:
        self.session.enable()
        self._t_activated = self._clock()
        self._steps_done = 0
        self._running = True

    def _deactivate(self) -> None:
        self._catch_up()
        self._running = False
        self.session.disable()

    def _close(self) -> None:
        self._core.close()
        self._session = None

    def _catch_up(self) -> None:
        """Real time: advance the session by the physics steps elapsed on the wall clock."""
        session = self._session
        if self._lockstep or session is None or not self._running:
            return
        step_s = session.plant.config.physics_step_s
        due = math.floor((self._clock() - self._t_activated) / step_s) - self._steps_done
        if due > 0:
            session.advance(due * step_s)
            self._steps_done += due

    # the per-tick hooks run only while configured (the base checks the state), so the
    # session is there; they read it directly rather than through the property
    def _advance(self, period_s: float) -> None:
        if self._lockstep:
            self._session.advance(period_s)  # type: ignore[union-attr]

    def _write(self, cmd: Command) -> None:
        if not self._lockstep:
            self._catch_up()
        self._session.set_velocity(cmd.seq, cmd.velocity_mm_s)  # type: ignore[union-attr]

    def _read(self) -> Observation:
        if not self._lockstep:
            self._catch_up()
        self._seq += 1
        sample = self._session.sample(with_frame=self._with_frame)  # type: ignore[union-attr]
        return observation_from_sample(self._seq, sample)
