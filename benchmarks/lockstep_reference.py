"""The floor of the lockstep tick: ``paper-static`` without the framework.

The same work as one lockstep tick of ``hil-bench run paper-static`` with the preset
pairing, written as one plain loop with no driver, plant service, supervisor, row
builder or run-log writer: per tick the same PyBullet calls as the kinematic plant (one
link state for the hand, one Jacobian, one joint reset), the same camera projection and
seeded image noise, the project's own ADRC (:class:`hil_bench.adrc.ImageSpaceADRC`),
the same damped least-squares joint rates, and one CSV row of the run log's columns
(floats written with ``repr``) written and flushed to the OS. The row holds what ours
holds in a lockstep analytic run: the measured and true positions, the TD and ESO
states, the true total disturbance (eq. 24, from the true image Jacobian and the
velocity the hand moved at), the controls, the stage times on the wall clock, the
sequence numbers and stamps, the hand's position and the joints.

What it leaves out is what the framework is for: the speed, acceleration and workspace
limits and the braking curves, the joint limits, the watchdog, sequence numbers and
stale checks, the probe, the supervisor's checks, the stage timings. So the ratio of
ours to this is what those cost, not an overhead that could be removed for free.

Setup (loading the URDF, putting the hand at its start) uses the project's plant and is
not timed. ``python benchmarks/lockstep_reference.py [--duration-s S]`` prints the
simulated seconds per wall second and the per-tick time; ``bench_lockstep_throughput``
runs it interleaved with ours.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

import pybullet as p

from hil_bench.adrc import ImageSpaceADRC
from hil_bench.adrc.presets import controller_preset
from hil_bench.plant import Plant
from hil_bench.plant.motion import dls_rates
from hil_bench.runner.rows import joint_columns, run_log_columns
from hil_bench.runner.run import scenario_pairing
from hil_bench.scenarios import load_scenario
from hil_bench.scenarios.plant import plant_config_from_scenario
from robots import robot_description


def run_reference(duration_s: float, out: Path) -> float:
    """Run ``paper-static`` for ``duration_s`` simulated seconds, logging to ``out``;
    returns the wall time of the loop, s."""
    scenario, path = load_scenario(
        "paper-static", ['controller.pairing="preset"', f"run.duration_s={duration_s}"]
    )
    plant = Plant(plant_config_from_scenario(scenario, path.parent))
    plant.reset_hand_px(scenario.plant.hand_start_px)
    world, camera = plant._world, plant.camera  # the floor reaches into the plant
    robot, link, client = world.robot_id, world.marker_link, world.client_id
    local_m, zeros = world._hand_local_m, world._zero_dofs
    columns = world._masked_columns
    dof_columns = world.joints.dof_columns
    joint_list, zero_rates = world._joint_index_list, world._zero_rates
    offset = world._marker_offset
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = camera._rows
    tx, ty, tz = camera.t_mm
    sx = -camera.fx_px if camera.mirrored else camera.fx_px
    fy = camera.fy_px
    noise = plant._noise
    pairing = scenario_pairing(scenario)
    h = scenario.controller.period_s
    adrc = ImageSpaceADRC(controller_preset(scenario.controller.preset), h)
    target = scenario.plant.target.position_px
    ref = (float(target[0]), float(target[1]))
    q = list(world.joint_position_tuple())
    u_prev = (0.0, 0.0)
    ticks = round(duration_s / h)
    log_columns = run_log_columns(joint_columns(robot_description(scenario.plant.robot)))
    width = len(log_columns)
    first_joint = width - len(q)  # the joints' columns end the row
    row: list[float] = [math.nan] * width
    error = first_error = math.nan
    float_repr = float.__repr__
    jhat_x, jhat_y = adrc.x.j_hat, adrc.y.j_hat
    now = time.perf_counter

    def hand_mm() -> tuple[float, float, float]:
        state = p.getLinkState(robot, link, computeForwardKinematics=True, physicsClientId=client)
        x, y, z = state[4]
        if offset:
            m = p.getMatrixFromQuaternion(state[5])
            ox, oy, oz = offset
            x += m[0] * ox + m[1] * oy + m[2] * oz
            y += m[3] * ox + m[4] * oy + m[5] * oz
            z += m[6] * ox + m[7] * oy + m[8] * oz
        return x * 1e3, y * 1e3, z * 1e3

    hand = hand_mm()
    applied = (0.0, 0.0, 0.0)
    with open(out, "w", encoding="utf-8") as log:
        log.write(",".join(log_columns) + "\n")
        started = previous = now()
        for k in range(ticks):
            tick_start = now()
            x, y, z = hand
            xc = r00 * x + r01 * y + r02 * z + tx
            yc = r10 * x + r11 * y + r12 * z + ty
            zc = r20 * x + r21 * y + r22 * z + tz
            true_px = (sx * xc / zc, -fy * yc / zc)
            # the true image Jacobian at the hand and the total disturbance (eq. 24)
            gx, gy = sx / (zc * zc), -fy / (zc * zc)
            jx = (
                gx * (r00 * zc - xc * r20),
                gx * (r01 * zc - xc * r21),
                gx * (r02 * zc - xc * r22),
            )
            jy = (
                gy * (r10 * zc - yc * r20),
                gy * (r11 * zc - yc * r21),
                gy * (r12 * zc - yc * r22),
            )
            nx, ny = noise.sample_pair_px()
            hand_px = (true_px[0] + nx, true_px[1] + ny)
            acquired = now()
            u_x, u_y = adrc.step(ref, hand_px)
            v = pairing.to_robot_velocity_mm_s(u_x, u_y)
            controlled = now()
            all_q = zeros.copy()
            for column, value in zip(dof_columns, q, strict=True):
                all_q[column] = value
            linear, _ = p.calculateJacobian(
                robot, link, local_m, all_q, zeros, zeros, physicsClientId=client
            )
            rows = [[r[c] * w for c, w in columns] for r in linear]
            qdot = dls_rates(rows, [v[0] / 1e3, v[1] / 1e3, v[2] / 1e3])
            q_seen, q = q, [qi + rate * h for qi, rate in zip(q, qdot, strict=True)]
            p.resetJointStatesMultiDof(
                robot,
                joint_list,
                [[v] for v in q],
                targetVelocities=zero_rates,
                physicsClientId=client,
            )
            last_hand, hand = hand, hand_mm()
            sent = now()
            dist = (
                jx[0] * applied[0] + jx[1] * applied[1] + jx[2] * applied[2] - jhat_x * u_prev[0],
                jy[0] * applied[0] + jy[1] * applied[1] + jy[2] * applied[2] - jhat_y * u_prev[1],
            ) if k else (0.0, 0.0)  # fmt: skip
            applied = ((hand[0] - last_hand[0]) / h, (hand[1] - last_hand[1]) / h,
                       (hand[2] - last_hand[2]) / h)  # fmt: skip
            u_prev = (u_x, u_y)
            ax, ay = adrc.x, adrc.y
            error = math.hypot(ref[0] - hand_px[0], ref[1] - hand_px[1])
            true_error = math.hypot(ref[0] - true_px[0], ref[1] - true_px[1])
            if k == 0:
                first_error = error
            t_s = k * h
            row[0:46] = (
                float(k), t_s, ref[0], ref[1], hand_px[0], hand_px[1], true_px[0], true_px[1],
                ref[0], ref[1], ax.x1, ay.x1, ax.x2, ay.x2, ax.z1, ay.z1, ax.z2, ay.z2,
                dist[0], dist[1], u_x, u_y, v[0], v[1], v[2], error, true_error,
                acquired - tick_start, 0.0, controlled - acquired, sent - controlled,
                tick_start - previous, math.nan, 0.0, math.nan, float(k), t_s, 0.0, 0.0,
                float(k - 1), t_s - h, 0.0, 0.0, x, y, z,
            )  # fmt: skip
            row[first_joint:] = q_seen  # (the state reported with the observation)
            previous = tick_start
            log.write(",".join([float_repr(c) for c in row]) + "\n")
            log.flush()
        wall_s = time.perf_counter() - started
    plant.close()
    # the floor must do the job too: the hand reached the target (settling takes ~4.3 s)
    if not error < (5.0 if duration_s >= 8.0 else first_error / 2):
        raise SystemExit(f"reference: final error {error:.1f} px; the loop is wrong")
    return wall_s


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--duration-s", type=float, default=12.0, help="simulated seconds")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        run_reference(args.duration_s, Path(tmp) / "warm.csv")
        wall_s = run_reference(args.duration_s, Path(tmp) / "run.csv")
    ticks = round(args.duration_s / 0.02)
    print(
        f"reference: {args.duration_s / wall_s:.1f} x real time "
        f"({wall_s / ticks * 1e6:.1f} us per tick)"
    )


if __name__ == "__main__":
    main()
