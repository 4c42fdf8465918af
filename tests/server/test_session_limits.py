"""The limits hold at the plant, edges included (docs/plant.md, "Limits at the edges").

The hand's motion is measured from its true positions once per servo cycle:
speed = position change over one cycle / the cycle; acceleration = change of that
velocity between consecutive cycles / the cycle.

* For any sequence of set-points (hypothesis: random directions and speeds up to
  1e5 mm/s, held 1..40 cycles, turned at random), the speed stays within the limit
  (+ 0.5 %: the position samples are float32 link states).
* Held into every face of the workspace box, the reach edge (the elbow's
  straight-arm margin), the inner reach and the joints' end stops, at any speed,
  the hand brakes within the acceleration limit + 10 %: the tolerance of deciding
  once a servo cycle, on a prediction of where the limit is.

Not claimed (issue 12 stays open for it): the acceleration bound for every
sequence. A set-point that turns while the hand slides along a joint limit can
change the hand's velocity faster: 4 of 1000 random sequences went past twice the
limit, 3.1 x at worst (``benchmarks/probe_plant_limits.py``, docs/plant.md).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hil_bench.scenarios import load_scenario
from hil_bench.server import PlantServerCore, SessionOptions
from hil_bench.server.session import ServoSession
from hil_bench.types import Vector3
from tests.helpers import core_for

SCENARIO, _ = load_scenario("paper-static", ["plant.noise.clip_px=0", "plant.noise.sigma_px=0"])
SERVO_S = 0.016
SPEED_TOLERANCE = 0.005
ACCEL_TOLERANCE = 0.10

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
    plant = session.plant
    positions = [plant.hand_position_mm()]
    seq = 0
    for velocity, cycles in segments:
        for _ in range(cycles):
            seq += 1
            session.set_velocity(seq, velocity)
            session.advance(SERVO_S)
            positions.append(plant.hand_position_mm())
    return np.diff(np.asarray(positions), axis=0) / SERVO_S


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


def test_the_speed_stays_within_the_limit_for_any_command_sequence(core: PlantServerCore) -> None:
    @settings(
        max_examples=60,
        deadline=None,
        derandomize=True,
        suppress_health_check=[HealthCheck.too_slow],
    )
    @given(st.lists(segment(), min_size=1, max_size=8))
    def prop(segments: list[tuple[Vector3, int]]) -> None:
        session = _fresh(core)
        speed = np.linalg.norm(_run(session, segments), axis=1)
        assert speed.max() <= session.max_speed_mm_s * (1 + SPEED_TOLERANCE), speed.max()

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
