"""The pure resolved-rate helpers."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from hil_bench.plant.motion import clamp_speed, clamp_to_box, dls_rates, resolve_joint_rates


def test_dls_inverts_a_well_conditioned_jacobian() -> None:
    jac = np.array([[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 2.0]])
    v = np.array([0.1, -0.2, 0.3])
    assert_allclose(jac @ np.array(dls_rates(jac.tolist(), v.tolist(), damping=1e-4)), v, rtol=1e-6)


def test_clamp_speed_keeps_direction() -> None:
    out = clamp_speed((300.0, 400.0, 0.0), 100.0)
    assert_allclose(out, [60.0, 80.0, 0.0], atol=1e-12)


def test_clamp_to_box_stops_at_the_wall_and_allows_moving_back() -> None:
    lo, hi = (-10.0, -10.0, -10.0), (10.0, 10.0, 10.0)
    pos = (9.0, 0.0, 12.0)
    out = clamp_to_box((100.0, 5.0, 50.0), pos, lo, hi, dt_s=0.1)
    assert_allclose(out, [10.0, 5.0, 0.0], atol=1e-12)
    back = clamp_to_box((0.0, 0.0, -50.0), pos, lo, hi, dt_s=0.1)
    assert_allclose(back, [0.0, 0.0, -50.0], atol=1e-12)


def test_resolve_rates_holds_a_joint_at_its_limit_and_scales_to_rate_limit() -> None:
    jac = np.eye(3).tolist()
    q = [1.0, 0.0, 0.0]  # joint 0 at its upper limit, pushed further
    lower, upper = [-1.0] * 3, [1.0] * 3
    qdot = resolve_joint_rates(jac, [1.0, 4.0, 0.0], q, lower, upper, [2.0] * 3, 0.1)
    assert qdot[0] == 0.0
    assert_allclose(qdot[1], 2.0, rtol=1e-3)


def test_resolve_rates_brings_a_joint_to_its_limit_exactly_and_the_others_go_on() -> None:
    jac = np.eye(3).tolist()
    q = [0.99, 0.0, 0.0]  # 0.01 short of the limit: at 1.0 it would pass it by 0.09
    lower, upper = [-1.0] * 3, [1.0] * 3
    qdot = resolve_joint_rates(jac, [1.0, 4.0, 0.0], q, lower, upper, [20.0] * 3, 0.1)
    assert_allclose(q[0] + qdot[0] * 0.1, 1.0)  # at the limit at dt, not short of it
    assert_allclose(qdot[1], 4.0, rtol=1e-3)  # a motion the limit does not block goes on


def test_resolve_rates_lets_the_free_joints_make_up_for_one_at_its_limit() -> None:
    # two joints drive x; the first is at its limit, so the second takes all of x
    jac = [[1.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]]
    qdot = resolve_joint_rates(jac, [1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [-1.0] * 3, [1.0] * 3,
                               [20.0] * 3, 0.1)  # fmt: skip
    assert qdot[0] == 0.0
    assert_allclose(qdot[1], 1.0, rtol=1e-3)


def test_dls_stays_accurate_for_a_rank_deficient_jacobian_with_large_entries() -> None:
    rng = np.random.default_rng(4)
    for _ in range(200):
        jac = rng.normal(0.0, 50.0, size=(3, 4))
        jac[:, rng.integers(0, 4, size=2)] = 0.0  # two joints frozen
        jac[2] = 0.0  # and no reach in z
        v = rng.normal(0.0, 1.0, size=3)
        damping = 0.01
        exact = jac.T @ np.linalg.solve(jac @ jac.T + damping**2 * np.eye(3), v)
        assert_allclose(dls_rates(jac.tolist(), v.tolist(), damping), exact, rtol=1e-9, atol=1e-12)


def test_a_joint_without_a_rate_limit_does_not_move() -> None:
    qdot = resolve_joint_rates(
        np.eye(3).tolist(), [1.0, 1.0, 0.0], [0.0] * 3, [-1.0] * 3, [1.0] * 3, [0.0, 2.0, 2.0], 0.01
    )
    assert_allclose(qdot, 0.0)


def test_resolve_rates_keeps_every_joint_within_its_bounds_on_a_jacobian_that_cycles() -> None:
    # a case whose active-set loop cycles to its cap (found by review): the result must
    # still keep each joint within its position limits over dt
    jac = [
        [-0.044378248892358425, -0.6540881023643684, 0.8033440190635845, 0.5249195401690187],
        [0.6057304950031149, 0.41986484629477777, -1.7921281278525063, 0.5715437498485301],
        [-0.22471243527341458, 0.025777755886112922, 0.9768001731987592, -0.2840397326944795],
    ]
    v = [0.004689352303300476, -1.297822528972781, -2.0314018428424863]
    q = [-1.0, -0.2615989683257747, -1.0, 1.0]
    dt = 0.1
    qdot = resolve_joint_rates(jac, v, q, [-1.0] * 4, [1.0] * 4, [math.inf] * 4, dt)
    for qi, rate in zip(q, qdot, strict=True):
        assert -1.0 - 1e-12 <= qi + rate * dt <= 1.0 + 1e-12


@settings(max_examples=300, deadline=None)
@given(
    st.lists(st.floats(-2.0, 2.0), min_size=12, max_size=12),
    st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3),
    st.lists(st.sampled_from([-1.0, 1.0, 0.0, 0.5, -0.9]), min_size=4, max_size=4),
)
def test_resolve_rates_never_leaves_the_position_limits(
    flat: list[float], v: list[float], q: list[float]
) -> None:
    jac = [flat[0:4], flat[4:8], flat[8:12]]
    dt = 0.1
    qdot = resolve_joint_rates(jac, v, q, [-1.0] * 4, [1.0] * 4, [math.inf] * 4, dt)
    for qi, rate in zip(q, qdot, strict=True):
        assert -1.0 - 1e-9 <= qi + rate * dt <= 1.0 + 1e-9
