"""The controller-side supervisor: the run stops itself when the system is not working.

The same for every driver, it watches what the controller process sees and does,
and ends the run (:class:`~hil_bench.runtime.loop.RunStopped`, reason ``supervisor``)
with a machine-readable reason and a one-line message when (limits in the
scenario's ``[supervise]`` table, docs/verdicts.md):

====================  ================================================================
reason                when
====================  ================================================================
``watchdog_stop``     the robot reports ``WATCHDOG_STOP`` (its command watchdog stopped it)
``robot_fault``       the robot reports ``FAULT``
``robot_disabled``    two fresh observations in a row report the robot not ``ENABLED``
``no_fresh_obs``      ``stale_periods`` ticks in a row without a fresh observation
                      (sequence number or capture stamp not advancing: stale, frozen)
``feature_lost``      the hand or the target not found for longer than ``feature_lost_s``
``wrong_direction``   over ``direction_window_s`` the hand moved more than
                      ``direction_px`` against the command on one image axis
``diverging``         over the same window the error grew by more than
                      ``direction_px`` plus the target's own motion
``saturated``         the control at its saturation limit, or the plant reporting
                      ``LIMIT_ACTIVE``, for longer than ``saturated_s``
``hand_stalled``      commanded faster than ``stall_mm_s`` on average over ``stall_s``,
                      the hand moved less than ``stall_px`` in the image
``non_finite_control`` the controller computed a NaN or infinite velocity (never sent)
``plant_lag``         real time: the plant's clock behind the loop's by more than
                      ``plant_lag_s`` (a stalled plant)
====================  ================================================================

It is the loop's ``stop`` stage (:meth:`Supervisor.stop`, which also applies the
run's threshold stop) and wraps its ``control`` stage (:meth:`Supervisor.control`).
Positions are the measured ones (the controller's view); truth is never read.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable

from drivers.base import Driver
from drivers.lifecycle import DriverState
from drivers.types import Command, Observation
from hil_bench.errors import HilBenchError, LinkError, LinkTimeoutError
from hil_bench.runner.controller import EyeHandController
from hil_bench.runtime.loop import RunStopped, Tick
from hil_bench.scenarios.judging import SuperviseSpec
from hil_bench.types import PixelXY, RobotStatus, Vector3

__all__ = ["Supervisor", "link_stop", "stop_robot"]

_EDGE = 3  # samples averaged at each end of a window (the image noise is per sample)
_BAD_STATUS = RobotStatus.WATCHDOG_STOP | RobotStatus.FAULT


def _mean(points: list[PixelXY]) -> PixelXY:
    return (
        sum(p[0] for p in points) / len(points),
        sum(p[1] for p in points) / len(points),
    )


class Supervisor:
    """The supervisor of one run.

    Args:
        spec: the ``[supervise]`` limits.
        controller: the run's controller (its ADRC's gains and saturation, its last u).
        period_s: the sampling period ``h``, s.
        realtime: whether the loop runs in real time (the plant-lag rule).
        threshold_stop: the run's own stop condition (checked after the rules), or None.
    """

    def __init__(
        self,
        spec: SuperviseSpec,
        controller: EyeHandController,
        period_s: float,
        *,
        realtime: bool = False,
        threshold_stop: Callable[[Observation, Tick], bool] | None = None,
    ) -> None:
        self.spec = spec
        self.controller = controller
        self.period_s = period_s
        self.realtime = realtime
        self.threshold_stop = threshold_stop
        adrc = controller.adrc
        self._j_sign = (math.copysign(1.0, adrc.x.j_hat), math.copysign(1.0, adrc.y.j_hat))
        self._u_max = (adrc.x.u_max, adrc.y.u_max)
        self._direction_ticks = max(2 * _EDGE, round(spec.direction_window_s / period_s))
        self._stall_ticks = max(2 * _EDGE, round(spec.stall_s / period_s))
        self._newest_seq = -1
        self._newest_stamp_s = -math.inf
        self._no_fresh = 0
        self._missing = 0
        self._saturated = 0
        self._disabled = 0
        self._first: tuple[float, float] | None = None  # (loop time, plant stamp), real time
        # (hand, target, error, u_x, u_y, |U|) of the recent fresh observations with features
        self._window: deque[tuple[PixelXY, PixelXY, float, float, float, float]] = deque(
            maxlen=max(self._direction_ticks, self._stall_ticks) + 1
        )
        self._fresh = False
        self._hand: PixelXY | None = None
        self._target: PixelXY | None = None

    # -- the loop's stages ---------------------------------------------------------------
    def stop(self, obs: Observation, tick: Tick) -> bool:
        """The stop stage: raise :class:`RunStopped` if a rule fires, else the threshold's
        answer."""
        if self.spec.enabled:
            self._check_observation(obs, tick)
        return self.threshold_stop is not None and self.threshold_stop(obs, tick)

    def control(self, obs: Observation, tick: Tick) -> Vector3:
        """The control stage: the controller's velocity, checked before it is sent."""
        velocity = self.controller.control(obs, tick)
        if not self.spec.enabled:
            return velocity
        if not all(math.isfinite(v) for v in velocity):
            raise RunStopped(
                "non_finite_control",
                f"the controller computed a non-finite velocity {velocity} mm/s at sample "
                f"{tick.index}; it was not sent",
            )
        self._check_control(velocity, obs, tick)
        return velocity

    # -- rules on the observation --------------------------------------------------------
    def _check_observation(self, obs: Observation, tick: Tick) -> None:
        spec, h = self.spec, self.period_s
        self._fresh = fresh = obs.seq > self._newest_seq and obs.stamp_s > self._newest_stamp_s
        if fresh:
            self._newest_seq, self._newest_stamp_s = obs.seq, obs.stamp_s
            self._no_fresh = 0
        else:
            self._no_fresh += 1
            if self._no_fresh >= spec.stale_periods:
                raise RunStopped(
                    "no_fresh_obs",
                    f"no fresh observation for {self._no_fresh} periods "
                    f"({self._no_fresh * h * 1e3:.0f} ms): the newest is sample "
                    f"{self._newest_seq}, captured at {self._newest_stamp_s:.3f} s plant time "
                    f"(limit supervise.stale_periods = {spec.stale_periods})",
                )
        state = obs.robot_state
        if state is not None:  # the robot's own report, current even when the camera is not
            self._check_status(state.status, fresh, tick)
        self._hand, self._target = obs.hand_px, obs.target_px
        if self._hand is None or self._target is None:
            self._missing += 1
            if self._missing * h > spec.feature_lost_s + 1e-9:
                which = "hand" if self._hand is None else "target"
                if self._hand is None and self._target is None:
                    which = "hand or the target (the observation has neither)"
                raise RunStopped(
                    "feature_lost",
                    f"the {which} not found in the image for {self._missing * h:.2f} s "
                    f"(limit supervise.feature_lost_s = {spec.feature_lost_s} s)",
                )
        else:
            self._missing = 0
        if self.realtime and fresh:
            self._check_lag(obs.stamp_s, tick)

    def _check_status(self, status: RobotStatus, fresh: bool, tick: Tick) -> None:
        if status & _BAD_STATUS:
            if status & RobotStatus.WATCHDOG_STOP:
                raise RunStopped(
                    "watchdog_stop",
                    f"the robot reports WATCHDOG_STOP at sample {tick.index}: its command "
                    "watchdog stopped it (the plant's watchdog_ms)",
                )
            raise RunStopped("robot_fault", f"the robot reports FAULT at sample {tick.index}")
        if status & RobotStatus.ENABLED:
            self._disabled = 0
            return
        if not fresh:  # a repeated report counts once
            return
        self._disabled += 1
        if self._disabled >= 2:
            raise RunStopped(
                "robot_disabled",
                f"the robot reports it is not enabled in {self._disabled} fresh observations "
                f"in a row (status {status!r}) at sample {tick.index}",
            )

    def _check_lag(self, stamp_s: float, tick: Tick) -> None:
        if self._first is None:
            self._first = (tick.time_s, stamp_s)
            return
        lag_s = (tick.time_s - self._first[0]) - (stamp_s - self._first[1])
        if lag_s > self.spec.plant_lag_s:
            raise RunStopped(
                "plant_lag",
                f"the plant's clock is {lag_s:.3f} s behind the loop's at sample {tick.index} "
                f"(limit supervise.plant_lag_s = {self.spec.plant_lag_s} s): a stalled plant",
            )

    # -- rules on the control ------------------------------------------------------------
    def _check_control(self, velocity: Vector3, obs: Observation, tick: Tick) -> None:
        spec, h = self.spec, self.period_s
        u_x, u_y = self.controller.u_mm_s
        at_limit = any(
            u_max is not None and abs(u) >= u_max * (1.0 - 1e-9)
            for u, u_max in zip((u_x, u_y), self._u_max, strict=True)
        )
        state = obs.robot_state
        limited = state is not None and bool(state.status & RobotStatus.LIMIT_ACTIVE)
        self._saturated = self._saturated + 1 if at_limit or limited else 0
        if self._saturated * h > spec.saturated_s + 1e-9:
            what = "the control at its saturation limit" if at_limit else "the plant limiting it"
            raise RunStopped(
                "saturated",
                f"{what} for {self._saturated * h:.2f} s (u = ({u_x:.1f}, {u_y:.1f}) mm/s; "
                f"limit supervise.saturated_s = {spec.saturated_s} s)",
            )
        hand, target = self._hand, self._target
        if hand is None or target is None or not self._fresh or self.controller.held:
            return
        error = math.hypot(target[0] - hand[0], target[1] - hand[1])
        self._window.append((hand, target, error, u_x, u_y, math.hypot(*velocity)))
        self._check_direction(tick)
        self._check_stall(tick)

    def _check_direction(self, tick: Tick) -> None:
        n = self._direction_ticks
        if len(self._window) <= n:
            return
        recent = list(self._window)[-(n + 1) :]
        first, last = recent[:_EDGE], recent[-_EDGE:]
        hand0, hand1 = _mean([r[0] for r in first]), _mean([r[0] for r in last])
        limit_px = self.spec.direction_px
        for axis, name in ((0, "x"), (1, "y")):
            u_mean = sum(r[3] if axis == 0 else r[4] for r in recent) / len(recent)
            expected = self._j_sign[axis] * u_mean
            moved = hand1[axis] - hand0[axis]
            if expected != 0.0 and math.copysign(1.0, expected) * moved < -limit_px:
                raise RunStopped(
                    "wrong_direction",
                    f"image {name}: the hand moved {moved:+.1f} px over "
                    f"{self.spec.direction_window_s} s against the command (mean u_{name} "
                    f"{u_mean:+.1f} mm/s) at sample {tick.index}: a wrong control direction "
                    f"(limit supervise.direction_px = {limit_px} px)",
                )
        target0, target1 = _mean([r[1] for r in first]), _mean([r[1] for r in last])
        error0 = sum(r[2] for r in first) / _EDGE
        error1 = sum(r[2] for r in last) / _EDGE
        target_moved = math.dist(target0, target1)
        if error1 - error0 > limit_px + target_moved:
            raise RunStopped(
                "diverging",
                f"the image error grew from {error0:.1f} to {error1:.1f} px over "
                f"{self.spec.direction_window_s} s while the target moved {target_moved:.1f} px "
                f"(limit supervise.direction_px = {limit_px} px)",
            )

    def _check_stall(self, tick: Tick) -> None:
        n = self._stall_ticks
        if len(self._window) <= n:
            return
        recent = list(self._window)[-(n + 1) :]
        speed = sum(r[5] for r in recent) / len(recent)
        if speed <= self.spec.stall_mm_s:
            return
        moved = math.dist(
            _mean([r[0] for r in recent[:_EDGE]]), _mean([r[0] for r in recent[-_EDGE:]])
        )
        if moved < self.spec.stall_px:
            raise RunStopped(
                "hand_stalled",
                f"commanded {speed:.0f} mm/s on average for {self.spec.stall_s} s, the hand "
                f"moved {moved:.1f} px in the image (limits supervise.stall_mm_s = "
                f"{self.spec.stall_mm_s}, stall_px = {self.spec.stall_px}) at sample {tick.index}",
            )


def link_stop(exc: LinkError) -> RunStopped:
    """The stop for a link that failed during the run: ``link_timeout`` (the plant went
    silent for its timeout, named in the message) or ``link_lost``."""
    reason = "link_timeout" if isinstance(exc, LinkTimeoutError) else "link_lost"
    return RunStopped(reason, str(exc))


def stop_robot(driver: Driver, stamp_s: float) -> list[str]:
    """The supervisor's stop sequence: command zero velocity, disable and close the driver.

    Each step is best effort, because the link or the robot may be what failed; the
    errors met are returned as one line each (the stop itself already says why the
    run ended). The robot's own watchdog stops it where the link is gone.
    """
    failed: list[str] = []
    if driver.state is DriverState.ACTIVE:
        try:
            driver.write(Command(driver.last_command_seq + 1, (0.0, 0.0, 0.0), stamp_s))
        except HilBenchError as exc:
            failed.append(f"zero velocity: {exc}")
    try:
        driver.close()  # deactivates (disables) first
    except HilBenchError as exc:
        failed.append(f"disable and close: {exc}")
    return failed
