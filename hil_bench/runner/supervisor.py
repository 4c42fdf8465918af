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
``hand_stalled``      commanded faster than ``stall_mm_s`` net (the mean control vector)
                      over ``stall_s``, the hand moved less than ``stall_px`` in the image
``non_finite_control`` the controller computed a NaN or infinite velocity (never sent)
``plant_lag``         real time: the plant's clock behind the loop's by more than
                      ``plant_lag_s`` (a stalled plant)
``probe_failed``      the controller's probe could not tell the control directions
                      (raised by the controller; the reason is in the message)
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
_CHECK_EVERY = 5  # the window rules look every this many fresh samples
_isfinite = math.isfinite
_LIMIT = int(RobotStatus.LIMIT_ACTIVE)
_BAD_STATUS = RobotStatus.WATCHDOG_STOP | RobotStatus.FAULT


# one fresh sample: (hand x, hand y, target x, target y, error, the image velocity the
# controller expects from its command x, y (px/s), the command U x, y, z (mm/s))
_Sample = tuple[float, float, float, float, float, float, float, float, float, float]
_FIELDS = 10


class _Window:
    """The last ``n + 1`` fresh samples, with running sums of the expected image velocity
    and of the command (O(1) a tick)."""

    __slots__ = ("items", "size", "sum_px_x", "sum_px_y", "sum_vx", "sum_vy", "sum_vz")

    def __init__(self, n: int) -> None:
        self.items: deque[_Sample] = deque()
        self.size = n + 1
        self.sum_px_x = self.sum_px_y = self.sum_vx = self.sum_vy = self.sum_vz = 0.0

    def push(self, sample: _Sample) -> bool:
        """Add ``sample``; True once the window is full."""
        items = self.items
        items.append(sample)
        self.sum_px_x += sample[5]
        self.sum_px_y += sample[6]
        self.sum_vx += sample[7]
        self.sum_vy += sample[8]
        self.sum_vz += sample[9]
        if len(items) > self.size:
            old = items.popleft()
            self.sum_px_x -= old[5]
            self.sum_px_y -= old[6]
            self.sum_vx -= old[7]
            self.sum_vy -= old[8]
            self.sum_vz -= old[9]
        return len(items) == self.size

    def ends(self) -> tuple[_Sample, _Sample]:
        """The means of every field over the first three and the last three samples."""
        items = self.items
        a, b, c, x, y, z = items[0], items[1], items[2], items[-3], items[-2], items[-1]
        k = 1.0 / _EDGE
        first = tuple((a[i] + b[i] + c[i]) * k for i in range(_FIELDS))
        last = tuple((x[i] + y[i] + z[i]) * k for i in range(_FIELDS))
        return first, last  # type: ignore[return-value]


class Supervisor:
    """The supervisor of one run.

    Args:
        spec: the ``[supervise]`` limits.
        controller: the run's controller (its law's expected image motion and limit).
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
        direction_n = max(2 * _EDGE, round(spec.direction_window_s / period_s))
        stall_n = max(2 * _EDGE, round(spec.stall_s / period_s))
        self._direction = _Window(direction_n)
        self._stall = self._direction if stall_n == direction_n else _Window(stall_n)
        self._newest_seq = -1
        self._newest_stamp_s = -math.inf
        self._no_fresh = 0
        self._missing = 0
        self._saturated = 0
        self._disabled = 0
        self._first: tuple[float, float] | None = None  # (loop time, plant stamp), real time
        self._pushed = 0
        self._status: RobotStatus | None = None  # the last status checked, and its bits
        self._limited = False
        self._fresh = False
        self._hand: PixelXY | None = None
        self._target: PixelXY | None = None

    # -- the loop's stages ---------------------------------------------------------------
    def stop(self, obs: Observation, tick: Tick) -> bool:
        """The stop stage: raise :class:`RunStopped` if a rule fires, else the threshold's
        answer."""
        if self.spec.enabled:
            self._check_observation(obs, tick)
        if self.threshold_stop is None or self.controller.probing:  # the approach's rule
            return False
        return self.threshold_stop(obs, tick)

    def control(self, obs: Observation, tick: Tick) -> Vector3:
        """The control stage: the controller's velocity, checked before it is sent."""
        velocity = self.controller.control(obs, tick)
        if not self.spec.enabled:
            return velocity
        vx, vy, vz = velocity
        if not (_isfinite(vx) and _isfinite(vy) and _isfinite(vz)):
            raise RunStopped(
                "non_finite_control",
                f"the controller computed a non-finite velocity {velocity} mm/s at sample "
                f"{tick.index}; it was not sent",
            )
        if self.controller.probing:  # the probe's own moves: not the ADRC's to judge
            return velocity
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
            status = state.status
            if status is not self._status or self._disabled:  # (IntFlag ops are slow)
                self._check_status(status, fresh, tick)
        self._hand, self._target = obs.hand_px, obs.target_px
        # the probe moves the hand alone: the target only has to be seen for the approach
        target_needed = not self.controller.moving_to_probe
        if self._hand is None or (self._target is None and target_needed):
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
        self._status, self._limited = status, bool(int(status) & _LIMIT)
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
        controller = self.controller
        law = controller.law
        at_limit = law.at_limit
        limited = obs.robot_state is not None and self._limited
        if at_limit or limited:
            self._saturated += 1
            if self._saturated * h > spec.saturated_s + 1e-9:
                what = (
                    "the control at its saturation limit" if at_limit else "the plant limiting it"
                )
                vx, vy, vz = velocity
                raise RunStopped(
                    "saturated",
                    f"{what} for {self._saturated * h:.2f} s (command ({vx:.1f}, {vy:.1f}, "
                    f"{vz:.1f}) mm/s; limit supervise.saturated_s = {spec.saturated_s} s)",
                )
        else:
            self._saturated = 0
        hand, target = self._hand, self._target
        if hand is None or target is None or not self._fresh or controller.held:
            return
        hx, hy = hand
        tx, ty = target
        px_x, px_y = law.predicted_px_s(velocity)
        vx, vy, vz = velocity
        sample = (hx, hy, tx, ty, math.hypot(tx - hx, ty - hy), px_x, px_y, vx, vy, vz)
        self._pushed += 1
        check = self._pushed % _CHECK_EVERY == 0  # the window rules look every 5th sample
        direction_full = self._direction.push(sample)
        stall_full = direction_full if self._stall is self._direction else self._stall.push(sample)
        if check and direction_full:
            self._check_direction(tick)
        if check and stall_full:
            self._check_stall(tick)

    def _check_direction(self, tick: Tick) -> None:
        window, limit_px = self._direction, self.spec.direction_px
        n = len(window.items)
        first, last = window.ends()
        for axis, name, expected in ((0, "x", window.sum_px_x), (1, "y", window.sum_px_y)):
            moved = last[axis] - first[axis]
            if expected != 0.0 and math.copysign(1.0, expected) * moved < -limit_px:
                raise RunStopped(
                    "wrong_direction",
                    f"image {name}: the hand moved {moved:+.1f} px over "
                    f"{self.spec.direction_window_s} s against the command (the controller "
                    f"expected {expected / n:+.1f} px/s on image {name}) at sample "
                    f"{tick.index}: a wrong control direction "
                    f"(limit supervise.direction_px = {limit_px} px)",
                )
        error0, error1 = first[4], last[4]
        target_moved = math.hypot(last[2] - first[2], last[3] - first[3])
        if error1 - error0 > limit_px + target_moved:
            raise RunStopped(
                "diverging",
                f"the image error grew from {error0:.1f} to {error1:.1f} px over "
                f"{self.spec.direction_window_s} s while the target moved {target_moved:.1f} px "
                f"(limit supervise.direction_px = {limit_px} px)",
            )

    def _check_stall(self, tick: Tick) -> None:
        window, spec = self._stall, self.spec
        # the net command over the window: a command that only jitters about a hand
        # already at its target (image noise) has none, a hand held at a limit has
        n = len(window.items)
        speed = math.hypot(window.sum_vx / n, window.sum_vy / n, window.sum_vz / n)
        if speed <= spec.stall_mm_s:
            return
        first, last = window.ends()
        moved = math.hypot(last[0] - first[0], last[1] - first[1])
        if moved < spec.stall_px:
            raise RunStopped(
                "hand_stalled",
                f"commanded a net {speed:.0f} mm/s for {spec.stall_s} s, the hand "
                f"moved {moved:.1f} px in the image (limits supervise.stall_mm_s = "
                f"{spec.stall_mm_s}, stall_px = {spec.stall_px}) at sample {tick.index}",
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
