"""The limits hold at the plant, edges included (docs/plant.md, "Limits at the edges").

The hand's motion is measured from its true positions once per servo cycle:
speed = position change over one cycle / the cycle; acceleration = change of that
velocity between consecutive cycles / the cycle.

* For any sequence of set-points (hypothesis: random directions and speeds up to
  1e5 mm/s, held 1..40 cycles, turned at random, pushed into every edge), the speed
  stays within the limit (+ 0.5 %: the position samples are float32 link states)
  and the acceleration within the limit with one servo cycle of tolerance: the
  velocity changes by at most ``a h`` more than the limit's ``a h`` in any cycle
  (the braking is decided once a cycle on a prediction of where the limit is).
  Measured over 1000 random sequences (``benchmarks/probe_plant_limits.py``): 1.39 x
  the limit at worst, 13 of 1000 above 1.1 x.
* Held into every face of the workspace box, the reach edge (the elbow's
  straight-arm margin), the inner reach and the joints' end stops, at any speed,
  the hand brakes within the acceleration limit + 10 %.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hil_bench.scenarios import load_scenario
from hil_bench.server import PlantServerCore, SessionOptions
from hil_bench.server.session import ServoSession
from hil_bench.types import Vector3
from tests.helpers import core_for, hand_velocities_mm_s

SCENARIO, _ = load_scenario("paper-static", ["plant.noise.clip_px=0", "plant.noise.sigma_px=0"])
SERVO_S = 0.016
SPEED_TOLERANCE = 0.005
ACCEL_TOLERANCE = 0.10
ONE_CYCLE = 1.0  # a velocity change of up to a h more than the limit's a h, in one cycle

_EDGES: list[Vector3] = [  # every face, the outer and inner reach, the shoulder's end stops
    (1, 0, 0),
    (-1, 0, 0),
    (0, 1, 0),
    (0, -1, 0),
    (0, 0, 1),
    (0, 0, -1),
    (1, 1, 0),
    (-1, 1, 0),
    (1, -1, 0),
    (-1, -1, 0),
    (1, 0, 1),
    (0, -1, -1),
]


@pytest.fixture(scope="module")
def core() -> PlantServerCore:
    server = core_for(SCENARIO, servo_period_s=SERVO_S)
    yield server
    server.close()


def _fresh(core: PlantServerCore) -> ServoSession:
    if core.holder is not None:
        core.close_session(core.holder)
    session = core.open_session("p", SessionOptions(lockstep=True, period_s=SERVO_S))
    session.enable()
    return session


def _run(session: ServoSession, segments: list[tuple[Vector3, int]]) -> np.ndarray:
    """The hand's velocity (n, 3) mm/s, one row per servo cycle."""
    return hand_velocities_mm_s(session, segments, SERVO_S)


@st.composite
def segment(draw: st.DrawFn) -> tuple[Vector3, int]:
    """One set-point held for 1..40 servo cycles: into an edge, or anywhere."""
    if draw(st.booleans()):
        direction = np.asarray(draw(st.sampled_from(_EDGES)), dtype=float)
    else:
        direction = np.asarray(draw(st.tuples(*[st.floats(-1.0, 1.0)] * 3)), dtype=float)
    norm = float(np.linalg.norm(direction))
    speed = draw(st.sampled_from([0.0, 50.0, 400.0, 1000.0, 3000.0, 1e5]))
    v = direction / norm * speed if norm > 1e-6 else np.zeros(3)
    return (float(v[0]), float(v[1]), float(v[2])), draw(st.integers(1, 40))


def test_speed_and_acceleration_stay_within_the_limits_for_any_command_sequence(
    core: PlantServerCore,
) -> None:
    @settings(
        max_examples=int(os.environ.get("HIL_BENCH_LIMIT_EXAMPLES", "60")),
        deadline=None,
        derandomize=True,
        suppress_health_check=[HealthCheck.too_slow],
    )
    @given(st.lists(segment(), min_size=1, max_size=8))
    def prop(segments: list[tuple[Vector3, int]]) -> None:
        session = _fresh(core)
        v = _run(session, segments)
        speed = np.linalg.norm(v, axis=1)
        assert speed.max() <= session.max_speed_mm_s * (1 + SPEED_TOLERANCE), speed.max()
        if len(v) > 1:  # one servo cycle of tolerance: |dv| <= a (h + h) in any cycle
            accel = np.linalg.norm(np.diff(v, axis=0), axis=1) / SERVO_S
            assert accel.max() <= session.max_accel_mm_s2 * (1 + ONE_CYCLE), accel.max()

    prop()


@pytest.mark.parametrize("direction", _EDGES)
@pytest.mark.parametrize("speed_mm_s", [400.0, 1e5])
def test_a_push_into_every_edge_brakes_within_the_acceleration_limit(
    core: PlantServerCore, direction: Vector3, speed_mm_s: float
) -> None:
    session = _fresh(core)
    unit = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    v = _run(session, [(tuple(unit * speed_mm_s), 150)])  # type: ignore[list-item]
    speed = np.linalg.norm(v, axis=1)
    accel = np.linalg.norm(np.diff(v, axis=0), axis=1) / SERVO_S
    free_mm = min(speed_mm_s, session.max_speed_mm_s) * len(v) * SERVO_S
    assert speed.sum() * SERVO_S < 0.9 * free_mm  # an edge stopped it, or turned it
    assert speed.max() <= session.max_speed_mm_s * (1 + SPEED_TOLERANCE)
    assert accel.max() <= session.max_accel_mm_s2 * (1 + ACCEL_TOLERANCE), accel.max()


def test_the_hand_turning_along_two_joint_limits_at_once_stays_within_one_cycle(
    core: PlantServerCore,
) -> None:
    # into the shoulder's end stop and the elbow's straight-arm margin together, then
    # up and sideways: the joint-rate solve used to hold the shoulder for good and the
    # hand's in-plane motion stopped dead (2.5 x the limit in one cycle)
    session = _fresh(core)
    diagonal = (-707.1067811865474, -707.1067811865474, 0.0)
    v = _run(session, [(diagonal, 32), ((541.5, -311.7, 780.8), 20)])
    accel = np.linalg.norm(np.diff(v, axis=0), axis=1) / SERVO_S
    assert accel.max() <= session.max_accel_mm_s2 * (1 + ACCEL_TOLERANCE), accel.max()
