"""One run-log row per tick (the columns of :data:`hil_bench.telemetry.RUN_LOG_COLUMNS`).

For a law with an extended state observer the true total disturbance of eq. (24) is
logged from the simulation's ground truth (the law's ``true_disturbance_px_s``, by
:func:`hil_bench.adrc.disturbance.total_disturbance_px_s`): over the period that
just ended the plant applied ``U`` with true image Jacobian ``J(W)``, and ``u`` are
the paired controls of ``U``. Image noise is measurement noise, not part of ``a``.
For a law that estimates the image Jacobian the true one is logged beside its
estimate.

Timing (``docs/timing.md``): every command's seq is remembered with the capture
time of the frame it was computed from. When the robot first reports a command
applied (``robot_state.last_applied_seq``), that row carries the end-to-end
latency ``applied time - capture time`` (both on the plant's clock), and every
earlier command never reported applied counts as lost.
"""

from __future__ import annotations

import math
import re

from drivers.base import Driver
from drivers.types import Observation
from hil_bench.controllers.law import TRUE_JACOBIAN_COLUMNS
from hil_bench.runner.controller import EyeHandController
from hil_bench.runtime.loop import TickOutcome
from hil_bench.telemetry import RUN_LOG_COLUMNS, Cell
from robots import RobotDescription

__all__ = ["RowBuilder", "joint_columns", "run_log_columns"]


def joint_columns(robot: RobotDescription) -> tuple[str, ...]:
    """The run-log columns of ``robot``'s driven joints, in its order: ``q_<joint>_rad``
    (revolute) or ``q_<joint>_m`` (prismatic), with any character of the joint's name
    that a column name cannot hold (not a letter, digit or ``_``) as ``_``."""
    return tuple(
        f"q_{re.sub(r'[^A-Za-z0-9_]', '_', name)}_{unit}"
        for name, unit in zip(robot.joints, robot.joint_units, strict=True)
    )


def run_log_columns(joints: tuple[str, ...] = ()) -> tuple[str, ...]:
    """A run's log columns: the standard ones, then the robot's joints' (:func:`joint_columns`)."""
    return RUN_LOG_COLUMNS + joints


class RowBuilder:
    """Builds each tick's log row and keeps the command bookkeeping across ticks.

    Args:
        controller: the eye-hand controller (its ADRC states are logged).
        driver: the run's driver (its ``last_latency_s`` is logged), or None.
        approach_start: the tick at which the approach begins, after the probe: the log's
            ``sample`` and ``t_s`` count from there, so the probe's rows are negative.
        period_s: the sampling period, s (for ``t_s``).
        joint_columns: the log columns of the robot's joints (:func:`joint_columns`);
            a report with another number of joints leaves them blank.
    """

    def __init__(
        self,
        controller: EyeHandController,
        driver: Driver | None = None,
        *,
        approach_start: int = 0,
        period_s: float = 0.0,
        joint_columns: tuple[str, ...] = (),
    ) -> None:
        self.controller = controller
        self._joint_columns = joint_columns
        self.driver = driver
        self._approach_start = approach_start
        self._approach_start_s = approach_start * period_s
        #: command seq -> capture time (s) of the fresh frame it was computed from
        self._capture_by_command: dict[int, float | None] = {}
        self._first_command: int | None = None
        self._newest_applied = -1
        #: commands sent but never seen applied
        self.lost_commands = 0
        #: commands sent
        self.sent_commands = 0

    def _applied(self, obs: Observation, row: dict[str, Cell]) -> None:
        state = obs.robot_state
        if state is None or state.last_applied_seq < 0:
            return
        seq = state.last_applied_seq
        row["applied_seq"] = seq
        row["applied_s"] = state.last_applied_stamp_s
        if seq <= self._newest_applied or seq not in self._capture_by_command:
            return
        floor = (
            self._newest_applied
            if self._newest_applied >= 0
            else (self._first_command if self._first_command is not None else seq) - 1
        )
        self.lost_commands += sum(1 for s in range(floor + 1, seq) if s in self._capture_by_command)
        self._newest_applied = seq
        capture_s = self._capture_by_command.pop(seq)
        for old in [s for s in self._capture_by_command if s < seq]:
            del self._capture_by_command[old]
        if capture_s is not None:
            row["e2e_latency_s"] = state.last_applied_stamp_s - capture_s

    def row(self, outcome: TickOutcome) -> dict[str, Cell]:
        """The log row of one tick."""
        controller = self.controller
        obs, timing, tick = outcome.observation, outcome.timing, outcome.tick
        hand, target = obs.hand_px, obs.target_px
        error = math.dist(hand, target) if hand is not None and target is not None else None
        row: dict[str, Cell] = {
            "sample": tick.index - self._approach_start,
            "t_s": tick.time_s - self._approach_start_s,
            "ref_x_px": None if target is None else target[0],
            "ref_y_px": None if target is None else target[1],
            "hand_x_px": None if hand is None else hand[0],
            "hand_y_px": None if hand is None else hand[1],
            "error_px": error,
            "t_acquire_s": timing.acquire_s,
            "t_detect_s": timing.detect_s,
            "t_control_s": timing.control_s,
            "t_send_s": timing.send_s,
            "period_s": timing.period_s,
            "period_error_s": timing.period_error_s,
            "overrun": 1 if timing.skipped_before > 0 else 0,
            "obs_seq": obs.seq,
            "capture_s": obs.stamp_s,
        }
        state = obs.robot_state
        if state is not None:
            age_s = state.time_s - obs.stamp_s  # the frame's age at use, on the plant's clock
            if age_s == age_s:  # (NaN where the robot does not report its clock)
                row["frame_age_s"] = age_s
            row["hand_x_mm"], row["hand_y_mm"], row["hand_z_mm"] = state.hand_mm
            joints = state.joints_rad
            if joints and len(joints) == len(self._joint_columns):
                row.update(zip(self._joint_columns, joints, strict=False))  # (lengths checked)
        truth = obs.truth
        if truth is not None:
            row["true_hand_x_px"], row["true_hand_y_px"] = truth.hand_px_true
            true_target = truth.target_px_true if truth.target_px_true is not None else target
            if true_target is not None:
                row["true_ref_x_px"], row["true_ref_y_px"] = true_target
                row["true_error_px"] = math.dist(truth.hand_px_true, true_target)
            # (the probe's moves: no law ran, so no disturbance it should have estimated)
            disturbance = (
                None
                if controller.probe_move
                else controller.law.true_disturbance_px_s(
                    truth.jacobian_px_per_mm, truth.applied_velocity_mm_s
                )
            )
            if disturbance is not None:
                row["dist_true_x_px_s"], row["dist_true_y_px_s"] = disturbance
            if controller.law.logs_jacobian:
                row.update(
                    zip(
                        TRUE_JACOBIAN_COLUMNS,
                        (v for r in truth.jacobian_px_per_mm for v in r),
                        strict=True,
                    )
                )
        self._applied(obs, row)
        if not outcome.final:
            if not controller.probe_move:
                row.update(controller.law.estimates())
            controls = controller.u_mm_s
            if controls is not None:
                row["u_x_mm_s"], row["u_y_mm_s"] = controls
            row["stale"] = 1 if controller.stale else 0
        command = outcome.command
        if command is not None:
            row["cmd_vx_mm_s"], row["cmd_vy_mm_s"], row["cmd_vz_mm_s"] = command.velocity_mm_s
            self.sent_commands += 1
            if self._first_command is None:
                self._first_command = command.seq
            self._capture_by_command[command.seq] = None if controller.held else obs.stamp_s
        latency = None if self.driver is None else self.driver.last_latency_s
        if latency is not None:
            row["latency_s"] = latency
        row["lost_commands"] = self.lost_commands
        return row
