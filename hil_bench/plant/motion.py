"""Resolved-rate motion: Cartesian hand velocity -> joint velocities.

Damped least squares, ``qdot = J^T (J J^T + lambda^2 I)^-1 v``, then joints that would
cross a position limit are frozen and the rest re-solved, and the whole vector is
scaled down if any joint exceeds its velocity limit (so the direction is kept).
Units: metres, radians (prismatic joints in m), seconds.

The solver works on plain Python floats: for a 3 x n Jacobian (n <= 7) that is
several times faster than numpy, whose per-call overhead dominates arrays this
small, and this runs every control period. The numpy-typed functions wrap it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from hil_bench.errors import LimitError
from hil_bench.types import Vector3

DEFAULT_DAMPING = 0.01


def finite_vector3(values: object, name: str) -> Vector3:
    """Three finite floats from a tuple or list of three numbers or a numeric (3,) array.

    Anything else -- a string, a set, an iterator, a (3, 1) array, NaN or inf -- raises
    :class:`hil_bench.errors.LimitError` naming ``name``. Plain floats: this checks
    every command.
    """
    try:
        if isinstance(values, tuple | list) and len(values) == 3:
            x, y, z = values[0], values[1], values[2]
            vector = (float(x), float(y), float(z))
        else:  # anything else must be a numeric (3,) array
            array = np.asarray(values, dtype=np.float64)
            if array.shape != (3,):
                raise ValueError(f"shape {array.shape}")
            vector = (float(array[0]), float(array[1]), float(array[2]))
    except (TypeError, ValueError):
        raise LimitError(f"{name} must be 3 numbers, got {values!r}") from None
    if not (math.isfinite(vector[0]) and math.isfinite(vector[1]) and math.isfinite(vector[2])):
        raise LimitError(f"{name} must be 3 finite numbers, got {values!r}")
    return vector


def dls_rates(
    jacobian_rows: Sequence[Sequence[float]],
    velocity_m_s: Sequence[float],
    damping: float = DEFAULT_DAMPING,
) -> list[float]:
    """Joint rates (n,) for a linear hand velocity (3,) through a Jacobian of 3 rows of n.

    ``J J^T + lambda^2 I`` is symmetric positive definite for ``damping`` > 0 and is
    solved by its LDL^T factorisation (backward stable, unlike the adjugate, when
    frozen joints leave J rank-deficient).
    """
    if len(jacobian_rows) != 3:
        raise ValueError(f"the Jacobian must have 3 rows, not {len(jacobian_rows)}")
    lam2 = damping * damping
    a00 = a11 = a22 = lam2
    a01 = a02 = a12 = 0.0
    for a, b, c in zip(*jacobian_rows, strict=True):  # the columns of J
        a00 += a * a
        a11 += b * b
        a22 += c * c
        a01 += a * b
        a02 += a * c
        a12 += b * c
    l10 = a01 / a00
    l20 = a02 / a00
    d1 = a11 - l10 * a01
    l21 = (a12 - l20 * a01) / d1
    d2 = a22 - l20 * a02 - l21 * l21 * d1
    v0, v1, v2 = velocity_m_s
    y1 = v1 - l10 * v0  # L y = v
    y2 = v2 - l20 * v0 - l21 * y1
    s2 = y2 / d2  # L^T s = D^-1 y
    s1 = y1 / d1 - l21 * s2
    s0 = v0 / a00 - l10 * s1 - l20 * s2
    return [a * s0 + b * s1 + c * s2 for a, b, c in zip(*jacobian_rows, strict=True)]


def clamp_speed(velocity: Vector3, max_speed: float) -> Vector3:
    """Scale ``velocity`` down to norm ``max_speed`` if it is faster (plain floats)."""
    speed = math.hypot(*velocity)
    if speed > max_speed:
        k = max_speed / speed
        return velocity[0] * k, velocity[1] * k, velocity[2] * k
    return velocity


def clamp_to_box(
    velocity: Sequence[float],
    position: Sequence[float],
    lower: Sequence[float],
    upper: Sequence[float],
    dt_s: float,
) -> Vector3:
    """Per axis, limit ``velocity`` so that ``position + velocity * dt_s`` stays in the box.

    An axis already outside the box may only move back towards it. Plain floats.
    """
    inv_dt = 1.0 / dt_s
    return (
        _clamp_axis(velocity[0], position[0], lower[0], upper[0], inv_dt),
        _clamp_axis(velocity[1], position[1], lower[1], upper[1], inv_dt),
        _clamp_axis(velocity[2], position[2], lower[2], upper[2], inv_dt),
    )


def _clamp_axis(v: float, x: float, lo: float, hi: float, inv_dt: float) -> float:
    v_max = (hi - x) * inv_dt
    if v_max < 0.0:
        v_max = 0.0
    v_min = (lo - x) * inv_dt
    if v_min > 0.0:
        v_min = 0.0
    return v_max if v > v_max else (v_min if v < v_min else v)


def resolve_joint_rates(
    jacobian_rows: Sequence[Sequence[float]],
    velocity_m_s: Sequence[float],
    q: Sequence[float],
    lower: Sequence[float],
    upper: Sequence[float],
    max_rate: Sequence[float],
    dt_s: float,
    damping: float = DEFAULT_DAMPING,
) -> list[float]:
    """Joint rates (n,) within position and velocity limits for hand velocity (3,).

    The damped least-squares rates with each joint's rate bounded so that it stays
    within its position limits over ``dt_s`` (``(lower - q) / dt_s <= qdot <=
    (upper - q) / dt_s``: 0 towards a limit it is at), by a small active-set
    solve: the joint that passes its bound by the most is held at it and the others
    are solved again for the rest of the hand velocity; a held joint the solution
    would rather move away from its bound is let go. Then the vector is scaled to the
    joints' rate limits. Plain floats in and out; ``jacobian_rows`` is 3 rows of n.
    """
    qdot = dls_rates(jacobian_rows, velocity_m_s, damping)  # free space: this one solve
    for i, rate in enumerate(qdot):
        if (rate > 0.0 and q[i] + rate * dt_s > upper[i]) or (
            rate < 0.0 and q[i] + rate * dt_s < lower[i]
        ):
            qdot = _bounded_rates(jacobian_rows, velocity_m_s, q, lower, upper, dt_s, damping, qdot)
            break

    ratio = 0.0  # the largest |qdot| / max_rate; a joint without a rate may not move
    for v, r in zip(qdot, max_rate, strict=True):
        if v:
            share = abs(v) / r if r > 0.0 else math.inf
            if share > ratio:
                ratio = share
    if ratio > 1.0:
        qdot = [v / ratio for v in qdot]
    return qdot


def _bounded_rates(
    jacobian_rows: Sequence[Sequence[float]],
    velocity_m_s: Sequence[float],
    q: Sequence[float],
    lower: Sequence[float],
    upper: Sequence[float],
    dt_s: float,
    damping: float,
    qdot: list[float],
) -> list[float]:
    """The active-set solve of :func:`resolve_joint_rates`, from the unconstrained ``qdot``."""
    n = len(q)
    inv_dt = 1.0 / dt_s
    low = [(lower[i] - q[i]) * inv_dt for i in range(n)]
    high = [(upper[i] - q[i]) * inv_dt for i in range(n)]
    fixed: dict[int, float] = {}  # joint -> the bound it is held at
    for _ in range(3 * n):
        worst, worst_over = -1, 0.0
        for i, rate in enumerate(qdot):
            if i in fixed:
                continue
            over = max(rate - high[i], low[i] - rate, 0.0)
            if over > worst_over:
                worst, worst_over = i, over
        if worst >= 0:
            rate = qdot[worst]
            fixed[worst] = min(max(rate, min(low[worst], 0.0)), max(high[worst], 0.0))
        else:  # feasible: let go of a held joint that would rather move off its bound
            residual = [
                sum(c * r for c, r in zip(row, qdot, strict=True)) - v
                for row, v in zip(jacobian_rows, velocity_m_s, strict=True)
            ]
            release, release_pull = -1, 0.0
            for i, bound in fixed.items():
                gradient = sum(row[i] * e for row, e in zip(jacobian_rows, residual, strict=True))
                gradient += damping * damping * qdot[i]
                # held at its high bound, it wants to go down if the gradient is positive
                pull = gradient if bound >= high[i] else -gradient
                if pull > release_pull:
                    release, release_pull = i, pull
            if release < 0:
                break
            del fixed[release]
        rows = [[0.0 if j in fixed else c for j, c in enumerate(row)] for row in jacobian_rows]
        target = [
            v - sum(row[j] * rate for j, rate in fixed.items())
            for v, row in zip(velocity_m_s, jacobian_rows, strict=True)
        ]
        qdot = dls_rates(rows, target, damping)
        for i, rate in fixed.items():
            qdot[i] = rate
    # the loop can cycle on rare Jacobians and stop at its cap outside the bounds (a
    # re-solve after a release is not a step to the nearest bound): the bounds win
    return [min(max(rate, min(low[i], 0.0)), max(high[i], 0.0)) for i, rate in enumerate(qdot)]
