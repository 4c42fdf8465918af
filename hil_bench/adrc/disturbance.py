"""The total disturbance ``a(t)`` of eq. (24): what the ESO is there to estimate.

Per image axis, the hand's image moves at ``p' = J U + w`` (eq. 18 with a process
disturbance ``w``) while the ADRC's model expects ``J_hat u``, so the rest is the
total disturbance::

    a = J U + w - diag(J_hat) u        (2,) px/s

``U`` is the Cartesian velocity the plant applied (mm/s), ``J`` its true 2x3 image
Jacobian (px/mm), ``u`` the two paired controls that ``U`` came from (mm/s) and
``J_hat`` the controller's gains (px/mm). ``w`` is a disturbance *of the plant's
motion* (the ideal plant's seeded ``w``). Measurement noise on the detected
position is not: it does not move the hand, so a plant whose only disturbance is
image noise (the PyBullet plant) has ``w = 0``.

This is the one formula for ``a``; the run log and the ideal plant both call it.
"""

from __future__ import annotations

from hil_bench.types import JacobianRows, PixelXY, Vector3

__all__ = ["total_disturbance_px_s"]


def total_disturbance_px_s(
    jacobian_px_per_mm: JacobianRows,
    velocity_mm_s: Vector3,
    u_mm_s: tuple[float, float],
    j_hat_px_per_mm: tuple[float, float],
    process_disturbance_px_s: PixelXY = (0.0, 0.0),
) -> PixelXY:
    """Eq. (24): ``a = J U + w - diag(J_hat) u`` per image axis, px/s (plain floats)."""
    (jx0, jx1, jx2), (jy0, jy1, jy2) = jacobian_px_per_mm
    vx, vy, vz = velocity_mm_s
    a_x = jx0 * vx + jx1 * vy + jx2 * vz - j_hat_px_per_mm[0] * u_mm_s[0]
    a_y = jy0 * vx + jy1 * vy + jy2 * vz - j_hat_px_per_mm[1] * u_mm_s[1]
    w_x, w_y = process_disturbance_px_s
    if w_x or w_y:  # (adding 0.0 would turn a logged -0.0 into 0.0)
        a_x, a_y = a_x + w_x, a_y + w_y
    return a_x, a_y
