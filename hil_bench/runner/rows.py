"""One run-log row per tick (the columns of :data:`hil_bench.telemetry.RUN_LOG_COLUMNS`).

The true total disturbance of eq. (24) is computed here, for the log only, from
the simulation's ground truth: over the period that just ended the plant applied
the hand velocity ``U`` and its true image Jacobian was ``J(W)``, so the hand's
image moved at ``J U`` while the controller's model expected ``J_hat u``;
``a = J U - J_hat u`` per image axis, with ``u`` the paired controls of ``U``.
Image noise is measurement noise, not part of ``a``.
"""

from __future__ import annotations

import math

from drivers.types import Observation
from hil_bench.runner.controller import EyeHandController
from hil_bench.runtime.loop import TickOutcome
from hil_bench.telemetry import Cell


def _true_disturbance_px_s(obs: Observation, controller: EyeHandController) -> tuple[Cell, Cell]:
    truth = obs.truth
    if truth is None:
        return None, None
    jac = truth.jacobian_px_per_mm
    velocity = truth.applied_velocity_mm_s
    u_x, u_y = controller.pairing.to_controller_mm_s(velocity)
    image_rate = [sum(j * v for j, v in zip(row, velocity, strict=True)) for row in jac]
    return (
        image_rate[0] - controller.adrc.x.j_hat * u_x,
        image_rate[1] - controller.adrc.y.j_hat * u_y,
    )


def tick_row(outcome: TickOutcome, controller: EyeHandController) -> dict[str, Cell]:
    """The log row of one tick."""
    obs, timing, tick = outcome.observation, outcome.timing, outcome.tick
    hand, target = obs.hand_px, obs.target_px
    error = math.dist(hand, target) if hand is not None and target is not None else None
    row: dict[str, Cell] = {
        "sample": tick.index,
        "t_s": tick.time_s,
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
    }
    truth = obs.truth
    if truth is not None:
        row["true_hand_x_px"], row["true_hand_y_px"] = truth.hand_px_true
        if target is not None:
            row["true_ref_x_px"], row["true_ref_y_px"] = target
            row["true_error_px"] = math.dist(truth.hand_px_true, target)
        row["dist_true_x_px_s"], row["dist_true_y_px_s"] = _true_disturbance_px_s(obs, controller)
    if not outcome.final:
        adrc = controller.adrc
        row.update({
            "td_x1_x_px": adrc.x.x1, "td_x1_y_px": adrc.y.x1,
            "td_x2_x_px_s": adrc.x.x2, "td_x2_y_px_s": adrc.y.x2,
            "eso_z1_x_px": adrc.x.z1, "eso_z1_y_px": adrc.y.z1,
            "eso_z2_x_px_s": adrc.x.z2, "eso_z2_y_px_s": adrc.y.z2,
            "u_x_mm_s": controller.u_mm_s[0], "u_y_mm_s": controller.u_mm_s[1],
        })
    if outcome.command is not None:
        vx, vy, vz = outcome.command.velocity_mm_s
        row.update({"cmd_vx_mm_s": vx, "cmd_vy_mm_s": vy, "cmd_vz_mm_s": vz})
    return row
