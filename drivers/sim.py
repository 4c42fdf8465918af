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
  write the session runs the servo cycles (``servo_period_s``) completed since
  the driver was activated, each under the commands that had arrived by its start,
  so a command moves the hand from the next cycle after it arrived and the loop's
  pacing (and its lateness) shows up in the plant as on a plant server.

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
from collections import deque
from collections.abc import Callable

from hil_bench.errors import ConfigError, LifecycleError, ProtocolError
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
from .camera.feed import ANALYTIC_PROJECTION, IN_PROCESS_RENDER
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
            sample.plant_time_s,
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
        self._cycles_done = 0
        self._running = False  # real time: the plant follows the wall clock while True
        #: real time: commands waiting for the next servo cycle, with their arrival times
        self._arrived: deque[tuple[float, Command]] = deque()
        #: real time: commands the robot refused when their cycle came (watchdog stop)
        self.refused_late = 0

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
        return IN_PROCESS_RENDER if rendered else ANALYTIC_PROJECTION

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
        self._cycles_done = 0
        self._arrived.clear()
        self._running = True

    def _deactivate(self) -> None:
        self._catch_up()
        self._running = False
        self._arrived.clear()
        self.session.disable()

    def _close(self) -> None:
        self._core.close()
        self._session = None

    def _catch_up(self) -> None:
        """Real time: run the servo cycles completed on the wall clock since activation.

        Before each cycle the commands that arrived by its start are handed to the
        session, so a command moves the hand from the first cycle that starts after it
        arrived (as on the plant servers; docs/drivers.md). A command the robot refuses
        then (its watchdog stopped it meanwhile) is counted in ``refused_late``.
        """
        session = self._session
        if self._lockstep or session is None or not self._running:
            return
        cycle_s = session.servo_period_s
        due = math.floor((self._clock() - self._t_activated) / cycle_s) - self._cycles_done
        queue = self._arrived
        for _ in range(max(0, due)):
            start = self._t_activated + self._cycles_done * cycle_s
            while queue and queue[0][0] <= start:
                _, cmd = queue.popleft()
                try:
                    session.set_velocity(cmd.seq, cmd.velocity_mm_s)
                except (LifecycleError, ProtocolError):
                    self.refused_late += 1
            session.advance(cycle_s)
            self._cycles_done += 1

    # the per-tick hooks run only while configured (the base checks the state), so the
    # session is there; they read it directly rather than through the property
    def _advance(self, period_s: float) -> None:
        if self._lockstep:
            self._session.advance(period_s)  # type: ignore[union-attr]

    def _write(self, cmd: Command) -> None:
        session = self._session
        if self._lockstep:
            session.set_velocity(cmd.seq, cmd.velocity_mm_s)  # type: ignore[union-attr]
            return
        self._catch_up()
        if not session.enabled:  # type: ignore[union-attr]  # refused now, as a server would
            session.set_velocity(cmd.seq, cmd.velocity_mm_s)  # type: ignore[union-attr]
        self._arrived.append((self._clock(), cmd))

    def _read(self) -> Observation:
        if not self._lockstep:
            self._catch_up()
        self._seq += 1
        sample = self._session.sample(with_frame=self._with_frame)  # type: ignore[union-attr]
        return observation_from_sample(self._seq, sample)
