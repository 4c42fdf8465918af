"""Resolved-rate motion: Cartesian hand velocity -> joint velocities (pure numpy).

Damped least squares, ``qdot = J^T (J J^T + lambda^2 I)^-1 v``, then joints that would
cross a position limit are frozen and the rest re-solved, and the whole vector is
scaled down if any joint exceeds its velocity limit (so the direction is kept).
Units: metres, radians (prismatic joints in m), seconds.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

DEFAULT_DAMPING = 0.01


def dls_joint_velocity(
    jacobian: FloatArray, velocity_m_s: FloatArray, damping: float = DEFAULT_DAMPING
) -> FloatArray:
    """Joint rates (n,) for a linear hand velocity (3,) through a (3, n) Jacobian."""
    jjt = jacobian @ jacobian.T
    solved = np.linalg.solve(jjt + (damping * damping) * np.eye(jjt.shape[0]), velocity_m_s)
    return np.asarray(jacobian.T @ solved, dtype=np.float64)


def clamp_speed(velocity: FloatArray, max_speed: float) -> FloatArray:
    """Scale ``velocity`` (3,) down to norm ``max_speed`` if it is faster."""
    speed = float(np.linalg.norm(velocity))
    if speed > max_speed:
        return velocity * (max_speed / speed)
    return velocity


def clamp_to_box(
    velocity: FloatArray, position: FloatArray, lower: FloatArray, upper: FloatArray, dt_s: float
) -> FloatArray:
    """Per axis, limit ``velocity`` so that ``position + velocity * dt_s`` stays in the box.

    An axis already outside the box may only move back towards it.
    """
    v_max = np.maximum((upper - position) / dt_s, 0.0)
    v_min = np.minimum((lower - position) / dt_s, 0.0)
    return np.clip(velocity, v_min, v_max)


def resolve_rates(
    jacobian: FloatArray,
    velocity_m_s: FloatArray,
    q: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    max_rate: FloatArray,
    dt_s: float,
    damping: float = DEFAULT_DAMPING,
) -> FloatArray:
    """Joint rates (n,) within position and velocity limits for hand velocity (3,)."""
    active = np.ones(q.shape[0], dtype=bool)
    qdot = np.zeros_like(q)
    for _ in range(q.shape[0]):
        j_active = jacobian * active
        qdot = dls_joint_velocity(j_active, velocity_m_s, damping) * active
        q_next = q + qdot * dt_s
        crossing = active & (((q_next > upper) & (qdot > 0)) | ((q_next < lower) & (qdot < 0)))
        if not crossing.any():
            break
        active &= ~crossing
        qdot = qdot * active
    ratio = float(np.max(np.abs(qdot) / max_rate)) if qdot.size else 0.0
    if ratio > 1.0:
        qdot = qdot / ratio
    return qdot
