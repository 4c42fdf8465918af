"""The two-axis ADRC on the ideal plant p' = J u + w with J != J_hat (eq. 25).

The plant: J = [[0.47, 0.1], [0.1, 0.47]] px/mm (J_hat is 0.9 for Table I, 0.4 and
0.6 for Tables II/III), a disturbance w drawn per period from a normal with
sigma = 5/3 px/s clipped to +-5 px/s (seeded). Periods: 20 ms for the
simulations (Table I), 10 ms for the experiment (Tables II/III) — the choice
is explained in docs/adrc.md and checked in test_stability.py.
"""

import math

import pytest

from hil_bench.adrc import ImageSpaceADRC, controller_preset
from hil_bench.ideal_plant import IdealImagePlant

J_TRUE = ((0.47, 0.1), (0.1, 0.47))
SIMULATION_PERIOD_S = 0.02
EXPERIMENT_PERIOD_S = 0.01


def _run(
    preset: str,
    h: float,
    start_px: tuple[float, float],
    target_px: tuple[float, float],
    duration_s: float,
    seed: int,
) -> list[tuple[float, float]]:
    controller = ImageSpaceADRC(controller_preset(preset), h)
    plant = IdealImagePlant(J_TRUE, start_px, noise_clip_px_s=5.0, seed=seed)
    p = start_px
    trajectory = []
    for _ in range(round(duration_s / h)):
        p = plant.step(controller.step(target_px, p), h)
        trajectory.append(p)
    return trajectory


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_table1_static_approach_settles_within_10px_and_holds_below_2px(seed: int) -> None:
    target = (200.0, -100.0)
    trajectory = _run("table1", SIMULATION_PERIOD_S, (0.0, 0.0), target, 12.0, seed)
    errors = [math.dist(p, target) for p in trajectory]
    settled = next(k for k, e in enumerate(errors) if e < 10.0)
    assert settled * SIMULATION_PERIOD_S < 6.0
    assert max(errors[settled:]) < 10.0
    last_2s = errors[-int(2.0 / SIMULATION_PERIOD_S) :]
    assert sum(last_2s) / len(last_2s) < 2.0


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_experiment_presets_reach_the_target_without_oscillation(seed: int) -> None:
    target = (113.0, 108.0)
    trajectory = _run("experiment", EXPERIMENT_PERIOD_S, (17.0, 4.0), target, 2.0, seed)
    errors = [math.dist(p, target) for p in trajectory]
    settled = next(k for k, e in enumerate(errors) if e < 10.0)
    assert settled < 40  # 0.4 s
    # no oscillation: once inside the threshold it stays inside, and neither axis
    # overshoots the target by as much as the threshold
    assert max(errors[settled:]) < 10.0
    overshoot_x = max(p[0] - target[0] for p in trajectory)
    overshoot_y = max(p[1] - target[1] for p in trajectory)
    assert overshoot_x < 10.0
    assert overshoot_y < 10.0
    assert errors[-1] < 2.0


def test_saturation_limits_the_control_and_the_observer_does_not_wind_up() -> None:
    params = controller_preset("table1")
    limit = 40.0
    limited = type(params)(
        x=params.x.replace(u_max_mm_s=limit), y=params.y.replace(u_max_mm_s=limit)
    )
    controller = ImageSpaceADRC(limited, SIMULATION_PERIOD_S)
    plant = IdealImagePlant(J_TRUE, (0.0, 0.0))
    p = (0.0, 0.0)
    target = (200.0, -100.0)
    peak = 0.0
    for _ in range(int(20.0 / SIMULATION_PERIOD_S)):
        u = controller.step(target, p)
        peak = max(peak, abs(u[0]), abs(u[1]))
        p = plant.step(u, SIMULATION_PERIOD_S)
    assert peak <= limit
    assert math.dist(p, target) < 1.0
    # fed the applied (saturated) u, z2 ends near the true disturbance, not a wound-up value
    assert abs(controller.x.z2) < 5.0


def test_the_observer_is_fed_the_control_the_plant_reports_as_applied() -> None:
    controller = ImageSpaceADRC(controller_preset("table1"), SIMULATION_PERIOD_S)
    controller.step((100.0, 0.0), (0.0, 0.0))
    controller.set_applied((3.0, -2.0))
    assert (controller.x.u, controller.y.u) == (3.0, -2.0)


def test_the_first_step_starts_the_td_and_eso_at_the_measured_hand_position() -> None:
    controller = ImageSpaceADRC(controller_preset("table1"), SIMULATION_PERIOD_S)
    controller.step((200.0, -100.0), (17.0, 4.0))
    # the TD has moved one period from the hand towards the target, not jumped
    assert 17.0 < controller.x.x1 < 40.0
    assert controller.x.z1 == pytest.approx(17.0, abs=1.0)
